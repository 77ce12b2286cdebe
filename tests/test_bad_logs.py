"""Every bad log gets one clear line (docs/reliability.md, "Logs"), and a log that is only
unusual (a byte-order mark, a timestamp column, times in nanoseconds with the unit said,
a bag folder fdi-sim wrote) is read right. One absurd sample is skipped like a NaN: it
cannot wreck the samples after it."""

from __future__ import annotations

import gzip
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import fdi
from fdi.cli import diagnose as fdi_diagnose
from fdi.cli import sim as fdi_sim
from fdi.logs.files import read_log
from fdi.logs.schema import LogConfig, to_table

from .conftest import CONFIGS

REAL = CONFIGS / "reyes_kelly.yaml"
COLUMNS = ("fx", "fy")  # the paper's arm, sensor in the task frame


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A fault run's log (0.6 s, the bias at 0.3 s), as CSV, with its diagnosis."""
    out = tmp_path_factory.mktemp("made") / "run"
    argv = ["--robot", str(REAL), "--out", str(out), "--no-plots", "--scenario", "fault"]
    sets = ["--set", "simulation.horizon=0.6", "--set", "fault.onset=0.3"]
    assert fdi_sim.main([*argv, *sets, "--log", "csv"]) == 0
    robot = fdi.load_config(REAL).robot.build()
    log = read_log(out / "fault.log.csv", robot, COLUMNS, LogConfig())
    return out / "fault.log.csv", robot, log


def _diagnose(path: Path, tmp_path: Path, *sets: str) -> int:
    argv = [str(path), "--config", str(REAL), "--out", str(tmp_path / "d"), "--no-plots"]
    return fdi_diagnose.main([*argv, *(x for s in sets for x in ("--set", s))])


def _line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def _table(made) -> dict[str, np.ndarray]:
    _, robot, log = made
    return to_table(robot, log)


def _csv(path: Path, table: dict[str, np.ndarray], header: list[str] | None = None) -> Path:
    names = header or list(table)
    rows = np.stack([table[n] for n in (header or table)], axis=1)
    lines = [",".join(names)] + [",".join(repr(float(x)) for x in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _parquet(path: Path, columns: dict) -> Path:
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    pq.write_table(pa.table(columns), path)
    return path


def test_a_damaged_gzip_is_one_line(made, tmp_path, capsys):
    path, _, _ = made
    data = gzip.compress(path.read_bytes())
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(data[: len(data) // 2])
    assert _diagnose(cut, tmp_path) == 2
    assert _line(capsys).startswith(f"fdi-diagnose: error: {cut}: cannot read the log: ")
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF  # the deflate stream itself broken
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(bytes(flipped))
    assert _diagnose(bad, tmp_path) == 2
    assert _line(capsys).startswith(f"fdi-diagnose: error: {bad}: cannot read the log: ")


def test_a_gzip_that_inflates_past_the_limit_is_refused(made, tmp_path, capsys, monkeypatch):
    import fdi.logs.files as files

    path, _, _ = made
    small = tmp_path / "log.csv.gz"
    raw = path.read_bytes()
    small.write_bytes(gzip.compress(raw))
    limit = (small.stat().st_size + len(raw)) // 2  # more than the file, less than its text
    monkeypatch.setattr(files, "MAX_LOG_BYTES", limit)
    assert _diagnose(small, tmp_path) == 2
    assert _line(capsys) == f"fdi-diagnose: error: {small}: inflates to more than {limit} bytes"


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("text", "column fx holds string, expected numbers"),
        ("list", "column fx holds list<element: double>, expected numbers"),
        ("bool", "column fx holds bool, expected numbers"),
    ],
)
def test_a_parquet_column_of_anything_but_numbers_is_refused(kind, message, made, tmp_path, capsys):
    table = {k: v for k, v in _table(made).items()}
    n = len(table["t"])
    table["fx"] = {
        "text": [f"{x}" for x in table["fx"]],
        "list": [[float(x)] for x in table["fx"]],
        "bool": table["fx"] > 0,
    }[kind]
    path = _parquet(tmp_path / "log.parquet", table)
    assert n > 2 and _diagnose(path, tmp_path) == 2
    assert _line(capsys) == f"fdi-diagnose: error: {path}: {message}"


def test_an_unused_text_column_is_ignored(made, tmp_path, capsys):
    table = dict(_table(made))
    table["note"] = ["gripper open"] * len(table["t"])
    path = _parquet(tmp_path / "log.parquet", table)
    assert _diagnose(path, tmp_path) == 0


def test_a_timestamp_column_is_read_as_seconds(made, tmp_path):
    pa = pytest.importorskip("pyarrow")
    _, robot, log = made
    table = dict(_table(made))
    epoch = 1_700_000_000.0  # an absolute clock, as a driver stamps
    ns = np.round((table["t"] + epoch) * 1e9).astype(np.int64)
    table["t"] = pa.array(ns, type=pa.timestamp("ns"))
    got = read_log(_parquet(tmp_path / "log.parquet", table), robot, COLUMNS, LogConfig())
    assert np.all(np.abs(got.t - (log.t + epoch)) < 1e-6)  # [s]: to a microsecond


def test_a_duplicated_column_is_refused(made, tmp_path, capsys):
    table = _table(made)
    header = [*table, "fx"]
    path = tmp_path / "dup.csv"
    rows = np.stack([table[n] for n in table] + [table["fx"] + 1.0], axis=1)
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(repr, r)) for r in rows))
    assert _diagnose(path, tmp_path) == 2
    assert _line(capsys) == f"fdi-diagnose: error: {path}: column fx appears more than once"


def test_a_byte_order_mark_is_not_part_of_the_first_name(made, tmp_path):
    path, robot, log = made
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    got = read_log(bom, robot, COLUMNS, LogConfig())
    assert np.array_equal(got.t, log.t) and np.array_equal(got.wrench, log.wrench)


def test_times_in_nanoseconds_are_refused_with_the_hint_and_read_with_the_unit(
    made, tmp_path, capsys
):
    table = dict(_table(made))
    table["t"] = np.round(table["t"] * 1e9)
    path = _csv(tmp_path / "ns.csv", table)
    assert _diagnose(path, tmp_path) == 2
    assert _line(capsys) == (
        f"fdi-diagnose: error: {path}: t: the median period is 1e+06 s, expected a control "
        "log's (milliseconds); if the times are in ms, us or ns, say so with log.time_unit"
    )
    assert _diagnose(path, tmp_path, "log.time_unit=ns") == 0


@pytest.mark.parametrize("kind", ["character device", "fifo", "symlink loop"])
def test_a_log_path_that_is_no_file_is_one_line_and_never_hangs(kind, tmp_path, capsys):
    path = tmp_path / "log.csv"
    if kind == "character device":
        path = Path("/dev/zero")
        why = "not a regular file (a device, a FIFO or a socket)"
    elif kind == "fifo":
        os.mkfifo(path)
        why = "not a regular file (a device, a FIFO or a socket)"
    else:
        (tmp_path / "other.csv").symlink_to(path)
        path.symlink_to(tmp_path / "other.csv")
        why = "cannot be read: a symlink loop"
    assert _diagnose(path, tmp_path) == 2
    assert _line(capsys) == f"fdi-diagnose: error: {path}: {why}"


def test_a_file_beyond_the_size_limit_is_refused_before_it_is_read(tmp_path, capsys):
    from fdi.logs.files import MAX_LOG_BYTES

    big = tmp_path / "big.csv"
    with open(big, "wb") as f:  # sparse: no disk used
        f.truncate(MAX_LOG_BYTES + 1)
    assert _diagnose(big, tmp_path) == 2
    assert _line(capsys) == (
        f"fdi-diagnose: error: {big}: {MAX_LOG_BYTES + 1} bytes, expected a log of at most "
        f"{MAX_LOG_BYTES}"
    )


@pytest.mark.parametrize("channel", ["tau_joint1", "v_joint2", "fx"])
def test_one_absurd_sample_is_skipped_and_the_diagnosis_holds(channel, made, tmp_path):
    # a bit flip that makes one reading 1e308: that sample is invalid, like a NaN, and the
    # diagnosis of the log is the clean one's
    _, robot, log = made
    clean = fdi.diagnose(log, robot, fdi.load_config(REAL).observer)
    table = dict(_table(made))
    table[channel] = table[channel].copy()
    k = len(table["t"]) // 3  # before the fault's onset
    table[channel][k] = 1.0e308
    bad = read_log(_csv(tmp_path / "bad.csv", table), robot, COLUMNS, LogConfig())
    d = fdi.diagnose(bad, robot, fdi.load_config(REAL).observer)
    # a torque is the one applied over the period that ends at the next sample
    at = k + 1 if channel.startswith("tau") else k
    assert d.summary["invalid_samples"] == 1 and not d.series["valid"][at]
    assert np.all(np.isfinite(d.series["w"])) and np.all(np.isfinite(d.series["residual"]))
    assert d.summary["detection_time"] == clean.summary["detection_time"]
    w, w0 = np.array(d.summary["fault_estimate_final"]), clean.summary["fault_estimate_final"]
    assert np.abs(w - w0).max() < 0.05  # [N]: one sample of 600 missing


def test_an_empty_channel_is_refused_naming_it(made, tmp_path, capsys):
    table = dict(_table(made))
    table["v_joint1"] = np.full(len(table["t"]), np.nan)  # a JointState without velocities
    path = _csv(tmp_path / "empty.csv", table)
    assert _diagnose(path, tmp_path) == 2
    assert _line(capsys) == (
        f"fdi-diagnose: error: {path}: column v_joint1 holds no number (every sample is missing)"
    )


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_the_bag_folders_fdi_sim_writes_are_read_back(storage, made, tmp_path):
    pytest.importorskip("rosbags")
    out = tmp_path / "run"
    argv = ["--robot", str(REAL), "--out", str(out), "--no-plots", "--scenario", "fault"]
    sets = ["--set", "simulation.horizon=0.6", "--set", "fault.onset=0.3"]
    assert fdi_sim.main([*argv, *sets, "--log", storage]) == 0
    bag = next(p for p in out.iterdir() if p.is_dir())
    _, robot, log = made
    got = read_log(bag, robot, COLUMNS, LogConfig())
    assert np.array_equal(got.t, log.t) and np.array_equal(got.wrench, log.wrench)


def test_a_joint_state_topic_without_velocities_is_refused(made, tmp_path, capsys):
    pytest.importorskip("rosbags")
    from fdi.logs.rosbag import write_bag

    _, robot, log = made
    bag = tmp_path / "novel"
    write_bag(bag, robot, log._replace(v=np.full_like(log.v, np.nan)))
    assert _diagnose(bag, tmp_path) == 2
    line = _line(capsys)
    assert re.search(r"column v_joint1 holds no number \(every sample is missing\)$", line), line


def test_a_message_of_many_lines_is_one_line(tmp_path, capsys):
    # a bag whose metadata is not rosbag2's: the library's message spans lines, fdi's one
    pytest.importorskip("rosbags")
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 99\n  x:\n    - 1\n"
    )
    assert _diagnose(bag, tmp_path) == 2
    assert _line(capsys).startswith(f"fdi-diagnose: error: {bag}: cannot read the bag: ")


def test_a_copied_log_is_diagnosed_like_its_source(made, tmp_path):
    path, _, _ = made
    copy = tmp_path / "copy.csv"
    shutil.copy(path, copy)
    assert _diagnose(copy, tmp_path) == 0
