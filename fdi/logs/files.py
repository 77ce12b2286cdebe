"""Log files of an arm's runs: CSV and Parquet read and written, bags through fdi.logs.rosbag.

A log has one row per sample (docs/integrators.md; the schema is ``fdi.logs.schema``):

- ``t``: the sample time [s], increasing;
- ``q_<joint>``, ``v_<joint>``: each joint's position [rad or m] and velocity [rad/s or
  m/s], one column per joint of the model, named as in the URDF (a continuous joint by
  its angle, not cos/sin);
- ``tau_<joint>``: the joint torque [N m or N] applied over the period that starts at t
  (what the controller commanded at t), total unless ``log.torque`` says without gravity;
- the wrench ``fx fy fz tx ty tz`` [N, N m] in the sensor's frame and sign (fdi.model.sensor);
  with ``sensor.frame: task``, only the task axes' columns.

Columns are matched to Pinocchio's joint order by name, never by position; other columns
(fingers, locked joints, the simulator's own series) are ignored. ROS 2 bags are read by
``fdi.logs.rosbag`` into the same ``LogData``.
"""

from __future__ import annotations

import gzip
import io
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..core.errors import LogError
from ..io.atomic import atomic_write, write_csv
from ..model.robot import Robot
from .schema import LogConfig, LogData, from_table, to_table

__all__ = ["from_series", "read_log", "read_table", "write_log"]


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8", newline="") as f:
        header = f.readline().strip().split(",")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy warns on a file of no rows: said below
            data = np.loadtxt(f, delimiter=",", ndmin=2, dtype=float)
    if data.size == 0:
        raise LogError(f"{path}: a header and no samples")
    if data.shape[1] != len(header):
        raise LogError(f"{path}: {data.shape[1]} values per row for {len(header)} columns")
    return {name.strip(): data[:, i] for i, name in enumerate(header)}


def _read_parquet(path: Path) -> dict[str, np.ndarray]:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise LogError(
            f"{path}: reading Parquet needs pyarrow: pip install 'fdi-cobot[logs]'"
        ) from None
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV (.csv, .csv.gz) or Parquet (.parquet) log file."""
    p = Path(path)
    name = p.name.lower()
    try:
        if name.endswith((".csv", ".csv.gz")):
            return _read_csv(p)
        if name.endswith(".parquet"):
            return _read_parquet(p)
    except LogError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, EOFError) as exc:
        raise LogError(f"{p}: cannot read the log: {exc}") from None
    raise LogError(
        f"{p}: unknown log format; expected .csv, .csv.gz, .parquet, or a ROS 2 bag (a folder "
        "with metadata.yaml, or an .mcap or .db3 file)"
    )


def read_log(
    path: str | Path, robot: Robot, wrench_columns: tuple[str, ...], cfg: LogConfig
) -> LogData:
    """A CSV, Parquet or ROS 2 bag log on the arm's coordinates."""
    p = Path(path)
    if not p.exists():
        raise LogError(f"{p}: no such file or folder")
    if p.is_dir() or p.suffix.lower() in (".mcap", ".db3"):
        from .rosbag import read_bag  # rosbags only for bags

        return read_bag(p, robot, wrench_columns, cfg)
    return from_table(read_table(p), robot, wrench_columns, cfg, str(p))


def write_log(path: str | Path, robot: Robot, log: LogData) -> Path:
    """Write a log as CSV (full precision: it reads back to the same doubles; .csv.gz
    compressed) or Parquet, atomically; a ROS 2 bag with ``fdi.logs.rosbag.write_bag``."""
    p = Path(path)
    table = to_table(robot, log)
    name = p.name.lower()
    if name.endswith(".parquet"):
        import pyarrow as pa
        import pyarrow.parquet as pq

        def write(f: io.BufferedWriter) -> None:
            pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), f)

        return atomic_write(p, write)
    if name.endswith((".csv", ".csv.gz")):
        return write_csv(p, table, list(table))
    raise LogError(f"{p}: unknown log format; expected .csv, .csv.gz or .parquet")


def from_series(robot: Robot, series: Mapping[str, np.ndarray], source: str) -> LogData:
    """What a real arm would log of a simulated run (``fdi-sim`` writes it): the plant's
    configuration, the measured velocity, the applied torque and the force reading, in
    the task axes (``sensor.frame: task``)."""
    from ..model.sensor import WRENCH

    return LogData(
        t=series["t"],
        q=series["q"],
        v=series["v_measured"],
        tau=series["tau"],
        wrench=series["f_measured"],
        columns=tuple(WRENCH[r] for r in robot.rows),
        source=source,
    )
