"""The column schema of a logged run, and a log's columns on the arm's coordinates.

The schema (docs/integrators.md): ``t`` [s]; ``q_<joint>``, ``v_<joint>``, ``tau_<joint>``
per joint of the model, by URDF name (a continuous joint by its angle); the wrench columns
of the sensor (``fdi.model.sensor``). ``fdi.logs`` reads and writes files, ``fdi.logs.rosbag`` bags.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.errors import LogError
from ..core.frozen import record
from ..model.robot import Robot

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "CLOCKS",
    "TORQUE",
    "LogConfig",
    "LogData",
    "from_table",
    "joint_names",
    "schema_columns",
    "to_table",
    "total_torque",
]

TORQUE = ("total", "without_gravity")
CLOCKS = ("nominal", "stamps")
TIME_UNITS = {"s": 1.0, "ms": 1.0e-3, "us": 1.0e-6, "ns": 1.0e-9}  # [s] per unit of t
MAX_MEDIAN_PERIOD = 1.0  # [s]: a control log's samples are milliseconds apart, not seconds


@record
class LogConfig:
    """How a log is read. torque: 'total' (tau is everything the motors apply) or
    'without_gravity' (the robot compensates gravity itself and reports the rest, as
    libfranka does; g(q) is added back); joint_states, wrench: the ROS 2 topics of a bag;
    max_skew: the largest distance [s] between a joint-state stamp and the wrench taken for
    it (a sample without one is invalid); time_unit: the unit of a file's ``t`` column (s,
    ms, us or ns); clock: 'nominal' (each sample at the declared period's tick nearest its
    stamp, the stamps only ordering the samples and showing gaps: a real-time loop's
    stamps carry the transport's jitter, not its period) or 'stamps' (the stamps as the
    sample times); period [s]: the declared period (None: ``observer.period``, else the
    stamps' median period)."""

    torque: str = "total"
    joint_states: str = "/joint_states"
    wrench: str = "/wrench"
    max_skew: float = 5.0e-4
    time_unit: str = "s"
    clock: str = "nominal"
    period: float | None = None

    @classmethod
    def parse(cls, sec: Section, period: float | None = None) -> LogConfig:
        """The ``log`` section; period: the observer's, where the section declares none."""
        cfg = cls(
            torque=sec.choice("torque", TORQUE, "total"),
            joint_states=sec.string("joint_states", cls.joint_states),
            wrench=sec.string("wrench", cls.wrench),
            max_skew=sec.number("max_skew", cls.max_skew, positive=True),
            time_unit=sec.choice("time_unit", tuple(TIME_UNITS), "s"),
            clock=sec.choice("clock", CLOCKS, "nominal"),
            period=sec.number("period", period, positive=True) if sec.has("period") else period,
        )
        sec.done()
        return cfg


class LogData(NamedTuple):
    """A log on the arm's coordinates. t (N,) [s]; q (N, nq) Pinocchio configurations;
    v (N, n); tau (N, n) the torque applied over the period starting at each row (total);
    wrench (N, k) the sensor readings, columns named by ``columns``; frames: the frames
    the log names for its readings (a bag's ``header.frame_id``; none in a file); jitter:
    how far the stamps were from the period's ticks (``LogConfig.clock``)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    wrench: np.ndarray
    columns: tuple[str, ...]
    source: str
    frames: tuple[str, ...] = ()
    jitter: tuple[float, float] = (math.nan, math.nan)  # the stamps off the ticks: rms, max [s]
    stamps: np.ndarray | None = None  # (N,) [s] the log's own, where t is the ticks


def joint_names(robot: Robot) -> list[str]:
    """The model's joints in the order of its joint vector."""
    return [robot.model.names[i] for i in range(1, robot.model.njoints)]


def _angles_to_q(robot: Robot, angles: np.ndarray) -> np.ndarray:
    """(N, joints) angles to (N, nq) configurations: continuous joints as cos/sin."""
    if robot.nq == robot.nv:
        return angles
    cols = []
    for i, j in enumerate(robot.model.joints[1:]):
        if j.nq == 1:
            cols.append(angles[:, i])
        else:  # continuous: (cos, sin)
            cols.extend([np.cos(angles[:, i]), np.sin(angles[:, i])])
    return np.stack(cols, axis=1)


def _q_to_angles(robot: Robot, q: np.ndarray) -> np.ndarray:
    if robot.nq == robot.nv:
        return q
    cols, c = [], 0
    for j in robot.model.joints[1:]:
        if j.nq == 1:
            cols.append(q[:, c])
        else:
            cols.append(np.arctan2(q[:, c + 1], q[:, c]))
        c += j.nq
    return np.stack(cols, axis=1)


def schema_columns(robot: Robot, wrench_columns: Sequence[str]) -> list[str]:
    """The columns a log of ``robot`` must have: t, q_/v_/tau_<joint>, the wrench's."""
    joints = joint_names(robot)
    return ["t", *(f"{p}_{j}" for p in ("q", "v", "tau") for j in joints), *wrench_columns]


def _numbers(table: Mapping[str, np.ndarray], name: str, source: str) -> np.ndarray:
    """Column ``name`` as floats: numbers only (booleans, text and objects refused)."""
    a = np.asarray(table[name])
    if a.dtype.kind not in "iuf" or a.ndim != 1:
        raise LogError(f"{source}: column {name} holds {a.dtype} values, expected numbers")
    return a.astype(float, copy=False)


def from_table(
    table: Mapping[str, np.ndarray],
    robot: Robot,
    wrench_columns: tuple[str, ...],
    cfg: LogConfig,
    source: str,
) -> LogData:
    """A log's columns (name -> (N,) floats) on the arm's coordinates."""
    joints = joint_names(robot)
    wanted = schema_columns(robot, wrench_columns)
    missing = [c for c in wanted if c not in table]
    if missing:
        raise LogError(
            f"{source}: no column {', '.join(missing)}; expected t, q_/v_/tau_<joint> for the "
            f"joints {', '.join(joints)} and the wrench {', '.join(wrench_columns)}"
        )
    t = _numbers(table, "t", source) * TIME_UNITS[cfg.time_unit]
    if len(t) < 2:
        raise LogError(f"{source}: {len(t)} rows, expected at least 2 samples")
    bad = np.flatnonzero(~np.isfinite(t))
    if len(bad):
        raise LogError(
            f"{source}: t = {float(t[bad[0]])} at row {bad[0]}, expected a finite time [s]"
        )
    back = np.flatnonzero(np.diff(t) <= 0)
    if len(back):
        i = int(back[0]) + 1
        raise LogError(
            f"{source}: t = {float(t[i])!r} s at row {i} is not after row {i - 1}'s "
            f"{float(t[i - 1])!r} s; "
            "timestamps must increase"
        )
    period = float(np.median(np.diff(t)))
    if period > MAX_MEDIAN_PERIOD:
        raise LogError(
            f"{source}: t: the median period is {period:.6g} s, expected a "
            "control log's (milliseconds); if the times are in ms, us or ns, say so with "
            "log.time_unit"
        )
    stamps = t
    t, jitter = _clock(t, period, cfg, source)
    for name in wanted[1:]:
        if np.isnan(_numbers(table, name, source)).all():
            raise LogError(f"{source}: column {name} holds no number (every sample is missing)")

    def block(prefix: str) -> np.ndarray:
        return np.stack([_numbers(table, f"{prefix}_{j}", source) for j in joints], 1)

    q = _angles_to_q(robot, block("q"))
    v, tau = block("v"), block("tau")
    if cfg.torque == "without_gravity":
        tau = total_torque(robot, q, tau)
    wrench = np.stack([_numbers(table, c, source) for c in wrench_columns], axis=1)
    own = None if t is stamps else stamps
    return LogData(t, q, v, tau, wrench, wrench_columns, source, jitter=jitter, stamps=own)


def _clock(
    t: np.ndarray, median: float, cfg: LogConfig, source: str
) -> tuple[np.ndarray, tuple[float, float]]:
    """The sample times of ``cfg.clock``, and the stamps' jitter about the ticks of the
    declared period (rms, max) [s]. A tick is t0 + n / rate, as the simulator's clock
    (``fdi.core.clock``), so a simulated log's stamps are their own ticks, bit for bit."""
    period = cfg.period
    if period is None:
        # the mean period over the whole log, each gap counted in periods: jitter moves
        # the median, but not the span by more than the jitter
        ticks = float(np.sum(np.maximum(1.0, np.rint(np.diff(t) / median))))
        period = float(t[-1] - t[0]) / ticks
    # a period near a whole number of hertz is that rate: a declared one within rounding,
    # one from the stamps within 0.01 %
    tol = 1e-9 if cfg.period is not None else 1e-4
    hz = round(1.0 / period)
    rate = float(hz) if hz > 0 and abs(1.0 / hz - period) <= tol * period else 0.0
    if rate:
        period = 1.0 / rate
    n = np.rint((t - t[0]) / period)
    ticks = t[0] + (n / rate if rate > 0 else n * period)
    off = t - ticks
    jitter = (float(np.sqrt(np.mean(off * off))), float(np.max(np.abs(off))))
    if cfg.clock == "stamps":
        return t, jitter
    same = np.flatnonzero(np.diff(n) <= 0)
    if len(same):
        i = int(same[0]) + 1
        raise LogError(
            f"{source}: log.clock: nominal: rows {i - 1} and {i} (t = {float(t[i - 1])!r}, "
            f"{float(t[i])!r} s) fall on one tick of the {period:g} s period; expected one "
            "sample per period (log.period) or log.clock: stamps"
        )
    return ticks, jitter


def to_table(robot: Robot, log: LogData) -> dict[str, np.ndarray]:
    """A log's columns, as ``read_table`` returns them (torque written as total)."""
    joints = joint_names(robot)
    angles = _q_to_angles(robot, log.q)
    out: dict[str, np.ndarray] = {"t": log.t}
    for prefix, a in (("q", angles), ("v", log.v), ("tau", log.tau)):
        out.update({f"{prefix}_{j}": a[:, i] for i, j in enumerate(joints)})
    out.update({c: log.wrench[:, i] for i, c in enumerate(log.columns)})
    return out


def total_torque(robot: Robot, q: np.ndarray, tau_without_gravity: np.ndarray) -> np.ndarray:
    """The total joint torque from one reported without gravity (libfranka's commanded
    torque, for instance, to which the robot adds g(q) itself): tau + g(q). q (nq,) or
    (N, nq), tau (n,) or (N, n)."""
    q = np.asarray(q, dtype=float)
    tau = np.asarray(tau_without_gravity, dtype=float)
    if q.ndim == 1:
        return tau + robot.gravity(q)
    return tau + np.stack([robot.gravity(qk) for qk in q])
