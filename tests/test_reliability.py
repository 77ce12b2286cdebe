"""Bad input, interrupted runs and shared folders, family by family (docs/reliability.md):
every bad input is exit 2 and one line, an interrupt is exit 130 (SIGINT) or 143
(SIGTERM) with no traceback, and a run folder holds one run as a whole."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import fdi
from fdi.cli import robots as fdi_robots
from fdi.cli import sim as cli
from fdi.core import bounds as limits
from fdi.io.run_folder import RunFolder

from .conftest import CONFIGS, ROOT, URDF

REAL = CONFIGS / "reyes_kelly.yaml"
SHORT = ["--set", "simulation.horizon=0.05", "--set", "fault.onset=0.02"]


def _config(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _base() -> str:
    return REAL.read_text().replace("../robots/reyes_kelly.urdf", str(URDF))


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


# -- the config reader: never a hang or a traceback --------------------------------------------
def _alias_bomb() -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    return "\n".join(lines) + "\n"


READER = [
    (
        "alias bomb",
        lambda: _base() + "extra:\n" + textwrap.indent(_alias_bomb(), "  "),
        r"expands to more than 100000 values",
    ),
    (
        "3000 deep",
        lambda: "robot: " + "[" * 3000 + "]" * 3000 + "\n",
        r"nested more than 64 levels",
    ),
    ("binary", lambda: bytes(range(256)) * 8, r"not UTF-8 text"),
    ("latin-1", lambda: (_base() + "# caf\xe9\n").encode("latin-1"), r"not UTF-8 text"),
    (
        "null source",
        lambda: _base().replace(f"source: {URDF}", "source: null"),
        r"robot\.source: got None, expected a URDF path or an example-robot-data name",
    ),
    (
        "folder source",
        lambda: _base().replace(f"source: {URDF}", "source: ./"),
        r"is a folder, expected a URDF file",
    ),
    (
        "symlink loop",
        lambda: _base().replace(f"source: {URDF}", "source: loop.urdf"),
        r"URDF file not found: '.*loop\.urdf' \(a broken symlink or a symlink loop\)",
    ),
]


@pytest.mark.parametrize(("case", "make", "message"), READER, ids=[c[0] for c in READER])
def test_the_config_reader_refuses_in_one_line(case, make, message, tmp_path, capsys):
    (tmp_path / "loop.urdf").symlink_to(tmp_path / "loop2.urdf")
    (tmp_path / "loop2.urdf").symlink_to(tmp_path / "loop.urdf")
    content = make()
    path = tmp_path / "c.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    t0 = time.perf_counter()
    assert cli.main(["--robot", str(path), "--out", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - t0 < 10.0  # [s]: refused, not expanded or walked
    line = _one_line(capsys)
    assert line.startswith("fdi-sim: error: ") and re.search(message, line), line
    assert not (tmp_path / "out").exists()


def test_an_unreadable_config_is_one_line(tmp_path, capsys, monkeypatch):
    path = _config(tmp_path, _base())

    def denied(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", denied)  # root reads anything: say it did not
    assert cli.main(["--robot", str(path)]) == 2
    assert _one_line(capsys) == f"fdi-sim: error: {path}: cannot be read: Permission denied"


# -- values accepted but meaningless -----------------------------------------------------------
VALUES = [
    (
        "simulation.horizon=1.0e+300",
        r"simulation\.horizon: 1e\+300 s at dt = 0\.001 s is 1e\+303 samples, expected at most "
        r"100000000",
    ),
    (
        "simulation.dt=1.0e-300",
        r"simulation\.dt: got 1e-300 s, expected a control period in \[1e-06, 0\.1\] s",
    ),
    (
        "plant.substeps=1000000000000",
        r"plant\.substeps: got 1000000000000, expected at most 1000 RK4 substeps",
    ),
    (
        "observer.gamma=[1.0e+300, 1.0e+300]",
        r"observer\.gamma: the fault estimate's fastest time constant is .* expected at least "
        r"0\.01 of a period",
    ),
    (
        "observer.lambda=[1.0e+300, 200.0, 250.0, 350.0]",
        r"observer\.lambda: 1e\+300 1/s at dt = 0\.001 s is lambda dt = 1e\+297, expected at "
        r"most 100",
    ),
    (
        "plant.mass_scale=1.0e+300",
        r"plant\.mass_scale: got 1e\+300, expected a factor in \[0\.1, 10\.0\]",
    ),
    (
        "simulation.horizon=3000.0",
        r"simulation\.horizon: 3000\.0 s at dt = 0\.001 s records .* GiB per scenario, expected "
        r"at most 4 GiB",
    ),
]


@pytest.mark.parametrize(("setting", "message"), VALUES, ids=[v[0] for v in VALUES])
def test_meaningless_values_are_refused_before_anything_is_allocated(setting, message, capsys):
    if "3000" in setting:  # 3 million samples of the paper's arm fit; of a wider arm, not
        assert limits.check_horizon(1e-3, 3000.0, 40) == 3_000_001
        with pytest.raises(fdi.ConfigError, match=message):
            limits.check_horizon(1e-3, 3000.0, 200)
        return
    assert cli.main(["--robot", str(REAL), "--set", setting]) == 2
    line = _one_line(capsys)
    assert re.search(message, line), line


def test_a_fault_after_the_horizon_is_said(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["--robot", str(REAL), "--out", str(out), "--no-plots", "--scenario", "fault"]
    assert cli.main([*args, "--set", "simulation.horizon=0.05", "--log", "none"]) == 0
    err = capsys.readouterr().err
    assert (
        "fault.onset: 2.0 s is not before simulation.horizon = 0.05 s; the fault and "
        "accommodated scenarios have no fault" in err
    )


# -- non-physical arms -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            (r'<mass value="3.880"/>', '<mass value="0.0"/>'),
            "joint 'joint2': the links it moves ('link2', 'ee' and beyond) have no mass or inertia",
        ),
        (
            (r'<mass value="3.880"/>', '<mass value="-3.880"/>'),
            "link 'link2', 'ee' (joint 'joint2'): mass -3.88, expected a finite mass >= 0",
        ),
    ],
)
def test_a_non_physical_arm_is_refused_at_load_and_by_fdi_robots(edit, message, tmp_path, capsys):
    text = URDF.read_text().replace(*edit)
    text = (
        text.replace(
            'ixx="0.093" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.093"',
            'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
        )
        if "0.0" in edit[1]
        else text
    )
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    with pytest.raises(fdi.ModelError, match=re.escape(message)):
        fdi.load_robot(urdf, ee_frame="ee", task="xy")
    assert fdi_robots.main([str(urdf)]) == 2
    assert _one_line(capsys).startswith(f"fdi-robots: error: {message}")


def test_a_divergence_names_what_it_can_see():
    cfg = fdi.load_config(
        CONFIGS / "reyes_kelly_ideal.yaml",
        ["simulation.horizon=0.5", "simulation.dt=0.05", "controller.kp=5.0e+6"],
    )
    with pytest.raises(fdi.SimulationError) as err:
        fdi.simulate(cfg, "healthy", ideal=True)
    assert "times the largest effort limit (150 N m)" in str(err.value)
    assert "lower the gains or dt" not in str(err.value)


# -- output folders ----------------------------------------------------------------------------
def _sim(out: Path, *extra: str) -> int:
    return cli.main(["--robot", str(REAL), "--out", str(out), "--no-plots", *SHORT, *extra])


def test_a_rerun_replaces_the_folder_whole(tmp_path):
    out = tmp_path / "run"
    assert _sim(out) == 0
    assert _sim(out, "--scenario", "healthy", "--log", "none", "--csv") == 0
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["scenarios"]) == ["healthy"] and summary["completed"] is True
    assert sorted(p.name for p in out.iterdir()) == sorted([*summary["files"], "summary.json"])
    assert sorted(summary["files"]) == ["healthy.csv", "healthy.npz"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]  # no leftovers


def test_out_is_checked_before_anything_is_simulated(tmp_path, capsys, monkeypatch):
    import fdi.sim.scenarios  # fdi-sim imports it once a run starts

    monkeypatch.setattr(fdi.sim.scenarios, "simulate_all", lambda *a, **k: pytest.fail("ran"))
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert _sim(a_file) == 2
    assert (
        _one_line(capsys)
        == f"fdi-sim: error: --out: {a_file} is a file, expected a folder (new or an fdi run's)"
    )
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "cat.jpg").write_text("x")
    assert _sim(foreign) == 2
    assert "holds files that are not a run of fdi; give a new or empty folder" in _one_line(capsys)
    assert (foreign / "cat.jpg").exists()


def test_a_concurrent_run_is_refused_with_a_clear_line(tmp_path, capsys):
    out = tmp_path / "run"
    with RunFolder(out):  # another run holds the folder
        assert _sim(out) == 2
    line = _one_line(capsys)
    assert line == (
        f"fdi-sim: error: --out: {out} is being written by another fdi run (process "
        f"{os.getpid()}); wait for it, or choose another folder"
    )
    assert _sim(out) == 0  # released


def test_an_interrupt_while_a_scenario_is_written_keeps_it_whole(tmp_path, monkeypatch):
    # SIGINT arrives while the healthy scenario's CSV is written: it waits until the
    # scenario and the summary are written, then stops the run; the folder is published
    real = cli.write_csv

    def interrupted_write(path, series, names):
        if path.name == "healthy.csv":
            os.kill(os.getpid(), signal.SIGINT)
        return real(path, series, names)

    monkeypatch.setattr(cli, "write_csv", interrupted_write)
    out = tmp_path / "run"
    assert _sim(out, "--csv") == 130
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["scenarios"]) == ["healthy"] and summary["completed"] is False
    assert sorted(p.name for p in out.iterdir()) == sorted([*summary["files"], "summary.json"])
    assert "healthy.csv" in summary["files"] and "healthy.log.csv" in summary["files"]
    assert not [p for p in tmp_path.iterdir() if p.name not in (".run.lock", "run")]


def _command(*args: str) -> list[str]:
    code = "import sys; from fdi.cli.entry import sim; sys.argv[0] = 'fdi-sim'; sys.exit(sim())"
    return [sys.executable, "-c", code, *args]


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
# [s]: while fdi, numpy and Pinocchio load, then while it runs (before fdi's first line,
# in the interpreter's own start-up, no Python code can catch a signal)
@pytest.mark.parametrize("delay", [0.4, 2.0])
def test_a_signal_at_any_moment_is_one_line_and_its_exit_code(sig, code, delay, tmp_path):
    out = tmp_path / "run"
    # a 60 s horizon keeps the run going past 2 s (about 5 s here; the shipped 10 s run now
    # ends near 2 s, and a signal while the interpreter shuts down finds no handler)
    proc = subprocess.Popen(
        _command(
            "--robot",
            str(REAL),
            "--out",
            str(out),
            "--no-plots",
            "--log",
            "none",
            "--set",
            "simulation.horizon=60",
        ),
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        cwd=ROOT,
        text=True,
    )
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err  # at most one
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run.partial")]


def test_an_interrupt_among_the_figures_keeps_the_run_and_lists_what_is_there(
    tmp_path, monkeypatch
):
    import fdi.figures.paper as plots

    real, calls = plots.save_png, []

    def second_interrupts(fig, path):
        calls.append(path.name)
        out = real(fig, path)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return out

    monkeypatch.setattr(plots, "save_png", second_interrupts)
    out = tmp_path / "run"
    assert cli.main(["--robot", str(REAL), "--out", str(out), *SHORT, "--log", "none"]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["scenarios"]) == list(fdi.SCENARIOS) and summary["completed"] is False
    assert sorted(p.name for p in out.iterdir()) == sorted([*summary["files"], "summary.json"])
    assert set(calls[:2]) <= set(summary["files"])
