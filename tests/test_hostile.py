"""Never destroy a user's file (docs/reliability.md, "What fdi never overwrites"): a lock
path planted by someone else, an output that is a user's file, a device, a link or the
input itself, an output folder that holds the run's own inputs, a full disk. Each is one
line and an exit code, and every file that was there is still there, unchanged."""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import pytest

from fdi.cli import diagnose as fdi_diagnose
from fdi.cli import init as fdi_init
from fdi.cli import sim as fdi_sim

from .conftest import CONFIGS, URDF

REAL = CONFIGS / "reyes_kelly.yaml"
SHORT = ["--set", "simulation.horizon=0.05", "--set", "fault.onset=0.02", "--no-plots"]
SECRET = b"a file of the user's, never to be written by fdi\n"


def _line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def _made_log(tmp_path: Path) -> Path:
    """A fault run's CSV log, fdi-sim's, copied out of its run folder."""
    assert _sim(tmp_path / "made", "--log", "csv") == 0
    log = tmp_path / "log.csv"
    shutil.copy(tmp_path / "made" / "fault.log.csv", log)
    return log


def _diagnose(log: Path, out: Path) -> int:
    return fdi_diagnose.main([str(log), "--config", str(REAL), "--out", str(out), "--no-plots"])


def _victim(tmp_path: Path) -> Path:
    victim = tmp_path / "victim.txt"
    victim.write_bytes(SECRET)
    return victim


def _sim(out: Path, *extra: str) -> int:
    return fdi_sim.main(["--robot", str(REAL), "--out", str(out), *SHORT, *extra])


@pytest.mark.parametrize("command", ["fdi-sim", "fdi-diagnose"])
def test_a_lock_planted_as_a_symlink_is_refused_and_its_target_untouched(command, tmp_path, capsys):
    victim = _victim(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    (work / ".out.lock").symlink_to(victim)
    out = work / "out"
    if command == "fdi-sim":
        rc = _sim(out)
    else:
        log = _made_log(tmp_path)
        capsys.readouterr()
        rc = _diagnose(log, out)
    assert rc == 2
    assert _line(capsys) == (
        f"{command}: error: --out: the lock {work / '.out.lock'} is a symbolic link, which fdi "
        "does not follow; remove it"
    )
    assert victim.read_bytes() == SECRET and not out.exists()


@pytest.mark.parametrize("kind", ["fifo", "folder", "hard link"])
def test_a_lock_that_is_not_a_plain_file_of_its_own_is_refused(kind, tmp_path, capsys):
    victim = _victim(tmp_path)
    lock = tmp_path / ".out.lock"
    {"fifo": os.mkfifo, "folder": os.mkdir, "hard link": lambda p: os.link(victim, p)}[kind](lock)
    assert _sim(tmp_path / "out") == 2
    line = _line(capsys)
    assert line.startswith("fdi-sim: error: --out: ") and str(lock) in line, line
    assert victim.read_bytes() == SECRET


def test_an_out_folder_that_is_a_symlink_is_refused(tmp_path, capsys):
    real = tmp_path / "elsewhere"
    assert _sim(real) == 0
    link = tmp_path / "out"
    link.symlink_to(real)
    before = sorted(p.name for p in real.iterdir())
    assert _sim(link) == 2
    assert _line(capsys) == (
        f"fdi-sim: error: --out: {link} is a symbolic link; give the folder itself"
    )
    assert link.is_symlink() and sorted(p.name for p in real.iterdir()) == before


def test_fdi_diagnose_never_replaces_the_folder_that_holds_its_log(tmp_path, capsys):
    run = tmp_path / "run"
    assert _sim(run, "--log", "csv") == 0
    log = run / "fault.log.csv"
    kept = log.read_bytes()
    capsys.readouterr()
    rc = _diagnose(log, run)
    assert rc == 2
    assert _line(capsys) == (
        f"fdi-diagnose: error: --out: {run} holds {log}, an input of this run; a run replaces "
        "its folder whole: choose another folder"
    )
    assert log.read_bytes() == kept and (run / "summary.json").exists()


def test_fdi_sim_never_replaces_the_folder_that_holds_its_config_or_urdf(tmp_path, capsys):
    run = tmp_path / "run"
    assert _sim(run) == 0
    for name, text in (("c.yaml", REAL.read_text()), ("arm.urdf", URDF.read_text())):
        (run / name).write_text(text)
    config = (run / "c.yaml").read_text().replace("../robots/reyes_kelly.urdf", "arm.urdf")
    (run / "c.yaml").write_text(config)
    capsys.readouterr()
    assert fdi_sim.main(["--robot", str(run / "c.yaml"), "--out", str(run), *SHORT]) == 2
    assert f"holds {run / 'c.yaml'}, an input of this run" in _line(capsys)
    other = tmp_path / "c.yaml"
    other.write_text(config.replace("arm.urdf", str(run / "arm.urdf")))
    assert fdi_sim.main(["--robot", str(other), "--out", str(run), *SHORT]) == 2
    assert f"holds {run / 'arm.urdf'}, an input of this run" in _line(capsys)
    assert (run / "c.yaml").exists() and (run / "arm.urdf").exists()


def _init(out: Path, *extra: str) -> int:
    return fdi_init.main([str(URDF), "--tip", "ee", "--out", str(out), *extra])


def test_fdi_init_never_writes_over_a_file_without_force(tmp_path, capsys):
    victim = _victim(tmp_path)
    assert _init(victim) == 2
    assert _line(capsys) == (
        f"fdi-init: error: --out: {victim} exists; give another file, or --force to replace it"
    )
    assert victim.read_bytes() == SECRET
    assert _init(victim, "--force") == 0  # asked for: replaced, atomically
    assert victim.read_text().startswith("#") and "robot:" in victim.read_text()


@pytest.mark.parametrize("kind", ["the source URDF", "a fifo", "a symlink", "a folder"])
def test_fdi_init_never_writes_over_its_input_a_device_a_link_or_a_folder(kind, tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    shutil.copy(URDF, urdf)
    victim = _victim(tmp_path)
    out = tmp_path / "out"
    if kind == "the source URDF":
        out = urdf
    elif kind == "a fifo":
        os.mkfifo(out)
    elif kind == "a symlink":
        out.symlink_to(victim)
    else:
        out.mkdir()
    rc = fdi_init.main([str(urdf), "--tip", "ee", "--out", str(out), "--force"])
    assert rc == 2
    expected = {
        "the source URDF": "is the URDF this config is generated from",
        "a fifo": "is not a regular file (a device or a FIFO); fdi-init never replaces one",
        "a symlink": "is a symbolic link; give the file itself",
        "a folder": "is a folder, expected a config file to write",
    }[kind]
    assert _line(capsys) == f"fdi-init: error: --out: {out} {expected}"
    assert urdf.read_text() == URDF.read_text() and victim.read_bytes() == SECRET
    if kind == "a fifo":
        assert out.is_fifo()


def test_an_out_where_no_lock_can_be_made_is_one_line_before_anything_runs(capsys):
    # /proc takes no new files: the lock beside the folder fails, before any simulation
    assert _sim(Path("/proc/fdi-run")) == 2
    assert _line(capsys).startswith(
        "fdi-sim: error: --out: cannot make the lock /proc/.fdi-run.lock"
    )


@pytest.mark.parametrize("command", ["fdi-sim", "fdi-diagnose"])
def test_a_full_disk_is_one_line_and_leaves_nothing_half_written(
    command, tmp_path, capsys, monkeypatch
):
    # the second file written fails as a full disk does: one line, exit 1, no partial
    # folder, the earlier run untouched
    import fdi.io.atomic as atomic

    out = tmp_path / "out"
    assert _sim(out) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    log = _made_log(tmp_path)
    capsys.readouterr()
    real, calls = atomic.os.fsync, []

    def full(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd)

    monkeypatch.setattr(atomic.os, "fsync", full)
    if command == "fdi-sim":
        rc = _sim(out)
    else:
        rc = _diagnose(log, out)
    assert rc == 1
    assert _line(capsys) == f"{command}: error: No space left on device"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".out")) == [".out.lock"]
