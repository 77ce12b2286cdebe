"""The time series a run records, declared once: name, shape, unit, axes and meaning.

The same declaration lays out the recorder's columns (the loop writes one row per sample),
splits a recording into named arrays, names the CSV columns, and documents them
(docs/series.md is checked against it by a test).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

__all__ = ["SERIES", "Layout", "Series", "column_names", "layout", "split"]


class Series(NamedTuple):
    """One recorded quantity. size: '' (a scalar), 'nq', 'n' or 'm'; axes: how its
    components are named in a CSV ('config', 'joint' or 'task')."""

    name: str
    size: str
    unit: str
    meaning: str
    boolean: bool = False

    @property
    def axes(self) -> str:
        return {"nq": "config", "n": "joint", "m": "task"}.get(self.size, "")


# the order is the recorder's column order
SERIES: tuple[Series, ...] = (
    Series("t", "", "s", "sample time"),
    Series(
        "q", "nq", "rad", "joint configuration of the plant (cos/sin pairs for continuous joints)"
    ),
    Series("v", "n", "rad/s", "joint velocity of the plant"),
    Series("v_measured", "n", "rad/s", "joint velocity as measured (with its noise)"),
    Series("tau", "n", "N m", "torque applied over the period that starts at t"),
    Series("p", "m", "m, rad", "task coordinates (log3(R) on rotation entries)"),
    Series("p_d", "m", "m, rad", "desired task coordinates"),
    Series("f_true", "m", "N, N m", "interaction force f_ext that the arm exerts (Eq. 1's sign)"),
    Series("f_measured", "m", "N, N m", "force-sensor reading, faulty after the onset"),
    Series("fault_true", "m", "N, N m", "fault actually added to the reading"),
    Series("w", "m", "N, N m", "fault estimate of the observer"),
    Series(
        "w_used", "m", "N, N m", "estimate subtracted from the reading (0 when not accommodating)"
    ),
    Series("residual", "", "rad, rad/s", "the observer's residual ||e_x||"),
    Series("threshold", "", "rad, rad/s", "detection threshold"),
    Series("dead_zone", "", "rad, rad/s", "dead-zone threshold epsilon(t) of Eq. (18)"),
    Series("xi", "m", "m, rad", "impedance error the controller sees (against its own p_f)"),
    Series("xi_true", "m", "m, rad", "impedance error against the true force (Eq. 6)"),
    Series("task_error", "m", "m, rad", "p_d - p (log3(R_d R^T) on rotation entries)"),
    Series("alarm", "", "", "the alarm has latched", True),
    Series("exceed", "", "", "the residual is over the detection threshold", True),
    Series("adapting", "", "", "w moved this sample", True),
    Series("at_limit", "", "", "held for a joint at or near its position limit", True),
    Series("singular", "", "", "the controller damped a near-singular J", True),
    Series("accommodating", "", "", "w is subtracted from the reading", True),
    Series(
        "momentum_residual",
        "n",
        "N m",
        "the momentum observer's residual: external torque the sensor does not explain",
    ),
    Series(
        "momentum_ratio",
        "",
        "",
        "max over joints of the residual over (1 + margin) b and a jump's sampling error",
    ),
    Series(
        "diagnosis",
        "",
        "",
        "the diagnosis held at this sample: 0 none, 1 sensor fault, 2 contact, 3 ambiguous",
    ),
)
# each series' index, by name (a misspelt name fails at import); the kernels use these
_INDEX = {s.name: i for i, s in enumerate(SERIES)}
T = _INDEX["t"]
Q = _INDEX["q"]
V = _INDEX["v"]
V_MEAS = _INDEX["v_measured"]
TAU = _INDEX["tau"]
P = _INDEX["p"]
P_D = _INDEX["p_d"]
F_TRUE = _INDEX["f_true"]
F_MEAS = _INDEX["f_measured"]
FAULT_TRUE = _INDEX["fault_true"]
W = _INDEX["w"]
W_USED = _INDEX["w_used"]
RESIDUAL = _INDEX["residual"]
THRESHOLD = _INDEX["threshold"]
DEAD_ZONE = _INDEX["dead_zone"]
MOMENTUM_RESIDUAL = _INDEX["momentum_residual"]
MOMENTUM_RATIO = _INDEX["momentum_ratio"]
DIAGNOSIS = _INDEX["diagnosis"]
XI = _INDEX["xi"]
XI_TRUE = _INDEX["xi_true"]
TASK_ERROR = _INDEX["task_error"]
ALARM = _INDEX["alarm"]
EXCEED = _INDEX["exceed"]
ADAPTING = _INDEX["adapting"]
AT_LIMIT = _INDEX["at_limit"]
SINGULAR = _INDEX["singular"]
ACCOMMODATING = _INDEX["accommodating"]


class Layout(NamedTuple):
    """Where each series lives in a recording: its first column and its width."""

    start: np.ndarray  # (len(SERIES),) int64
    width: np.ndarray  # (len(SERIES),) int64
    columns: int


def layout(nq: int, n: int, m: int) -> Layout:
    sizes = {"": 1, "nq": nq, "n": n, "m": m}
    width = np.array([sizes[s.size] for s in SERIES], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(width)[:-1]]).astype(np.int64)
    return Layout(start, width, int(width.sum()))


def split(rec: np.ndarray, lay: Layout) -> dict[str, np.ndarray]:
    """A recording (samples, columns) as named arrays (booleans as bool), first axis time."""
    out: dict[str, np.ndarray] = {}
    for s, a, w in zip(SERIES, lay.start, lay.width, strict=True):
        block = rec[:, a : a + w]
        x = block[:, 0] if s.size == "" else block.copy()
        out[s.name] = x.astype(bool) if s.boolean else np.array(x)
    return out


def column_names(
    config_names: Sequence[str],
    joint_names: Sequence[str],
    task_names: Sequence[str],
    *,
    declared: Sequence[Series] = SERIES,
) -> list[str]:
    """CSV column names of the ``declared`` series (the simulator's by default):
    ``q_<coordinate>``, ``v_<joint>``, ``w_<task axis>``, ..."""
    names = {"config": config_names, "joint": joint_names, "task": task_names}
    out = []
    for s in declared:
        if s.size == "":
            out.append(s.name)
        else:
            out.extend(f"{s.name}_{a}" for a in names[s.axes])
    return out
