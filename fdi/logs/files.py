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

import errno
import gzip
import io
import os
import stat
import warnings
import zlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO

import numpy as np

from ..core.errors import LogError
from ..io.atomic import atomic_write, write_csv
from ..model.robot import Robot
from .schema import LogConfig, LogData, from_table, schema_columns, to_table

__all__ = ["MAX_LOG_BYTES", "from_series", "read_log", "read_table", "write_log"]


MAX_LOG_BYTES = 4 * 2**30  # a log file, or what a compressed one inflates to [bytes]
_SUFFIXES = (".csv", ".csv.gz", ".parquet")


def _lines(f: IO[str], path: Path) -> Iterator[str]:
    """The lines of a text stream, refused once they pass MAX_LOG_BYTES (a compressed file
    can inflate to far more than its own size)."""
    size = 0
    for line in f:
        size += len(line)
        if size > MAX_LOG_BYTES:
            raise LogError(f"{path}: inflates to more than {MAX_LOG_BYTES} bytes")
        yield line


def _read_csv(path: Path, wanted: Sequence[str] | None) -> dict[str, np.ndarray]:
    opener = gzip.open if path.suffix == ".gz" else open
    # utf-8-sig: a byte-order mark (spreadsheets write one) is not part of the first name
    with opener(path, "rt", encoding="utf-8-sig", newline="") as f:
        header = [name.strip() for name in f.readline().strip().split(",")]
        names = header if wanted is None else [n for n in header if n in wanted]
        twice = sorted({n for n in names if header.count(n) > 1})
        if twice:
            raise LogError(f"{path}: column {', '.join(twice)} appears more than once")
        use = [header.index(n) for n in names]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy warns on a file of no rows: said below
            data = np.loadtxt(
                _lines(f, path), delimiter=",", ndmin=2, dtype=float, usecols=use or None
            )
    if data.size == 0:
        raise LogError(f"{path}: a header and no samples")
    if not use and data.shape[1] != len(header):
        raise LogError(f"{path}: {data.shape[1]} values per row for {len(header)} columns")
    return {n: data[:, i] for i, n in enumerate(names)}


def _read_parquet(path: Path, wanted: Sequence[str] | None) -> dict[str, np.ndarray]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise LogError(
            f"{path}: reading Parquet needs pyarrow: pip install 'fdi-cobot[logs]'"
        ) from None
    meta = pq.read_metadata(path)
    names = [n for n in pq.read_schema(path).names if wanted is None or n in wanted]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise LogError(f"{path}: column {', '.join(twice)} appears more than once")
    if meta.num_rows * max(len(names), 1) * 8 > MAX_LOG_BYTES:
        raise LogError(
            f"{path}: {meta.num_rows} rows of {len(names)} columns is more than "
            f"{MAX_LOG_BYTES} bytes of samples"
        )
    table = pq.read_table(path, columns=names)
    out = {}
    for name in names:
        column = table.column(name)
        kind = column.type
        if pa.types.is_timestamp(kind) and name == "t":
            # the log's own clock, as seconds since the epoch
            per_second = {"s": 1, "ms": 10**3, "us": 10**6, "ns": 10**9}[kind.unit]
            ticks = column.cast(pa.int64()).to_numpy(zero_copy_only=False)
            out[name] = ticks / per_second
        elif pa.types.is_integer(kind) or pa.types.is_floating(kind):
            out[name] = column.to_numpy(zero_copy_only=False).astype(float)
        else:
            raise LogError(
                f"{path}: column {name} holds {kind}, expected numbers"
                + (" (seconds, or a timestamp)" if name == "t" else "")
            )
    return out


def _regular(path: Path) -> os.stat_result:
    """The status of a log file, refused unless it is a regular file of a bounded size."""
    try:
        info = path.stat()
    except OSError as exc:
        why = "a symlink loop" if exc.errno == errno.ELOOP else (exc.strerror or str(exc))
        raise LogError(f"{path}: cannot be read: {why}") from None
    if not stat.S_ISREG(info.st_mode):
        raise LogError(f"{path}: not a regular file (a device, a FIFO or a socket)")
    if info.st_size > MAX_LOG_BYTES:
        raise LogError(f"{path}: {info.st_size} bytes, expected a log of at most {MAX_LOG_BYTES}")
    return info


def read_table(path: str | Path, columns: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The columns of a CSV (.csv, .csv.gz) or Parquet (.parquet) log file, as arrays of
    numbers: those named in ``columns`` that the file has (all by default). A column of
    anything else (text, booleans, lists) is refused naming it; a Parquet timestamp ``t``
    is read as seconds since the epoch."""
    p = Path(path)
    name = p.name.lower()
    _regular(p)
    if not name.endswith(_SUFFIXES):
        raise LogError(
            f"{p}: unknown log format; expected .csv, .csv.gz, .parquet, or a ROS 2 bag (a "
            "folder with metadata.yaml, or an .mcap or .db3 file)"
        )
    try:
        if name.endswith(".parquet"):
            return _read_parquet(p, columns)
        return _read_csv(p, columns)
    except LogError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, EOFError, zlib.error) as exc:
        raise LogError(f"{p}: cannot read the log: {exc}") from None
    except Exception as exc:  # pyarrow's own errors: a truncated or foreign file
        raise LogError(f"{p}: cannot read the log: {type(exc).__name__}: {exc}") from None


def read_log(
    path: str | Path, robot: Robot, wrench_columns: tuple[str, ...], cfg: LogConfig
) -> LogData:
    """A CSV, Parquet or ROS 2 bag log on the arm's coordinates."""
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise LogError(f"{p}: no such file or folder")
    if p.is_dir() or p.suffix.lower() in (".mcap", ".db3"):
        from .rosbag import read_bag  # rosbags only for bags

        if not p.is_dir():
            _regular(p)
        return read_bag(p, robot, wrench_columns, cfg)
    wanted = schema_columns(robot, wrench_columns)
    return from_table(read_table(p, wanted), robot, wrench_columns, cfg, str(p))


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
