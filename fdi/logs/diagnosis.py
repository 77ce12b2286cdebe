"""A logged run through the observer: the diagnosis of a real arm's data.

``diagnose`` feeds a ``LogData`` to a ``FaultObserver`` sample by sample, exactly as a
1 kHz loop would: at row k the state and force of row k and the torque of row k - 1 (the
torque applied over the period that ended at row k), the wrench converted to the task axes
by the sensor model. Replaying a log that ``fdi-sim`` wrote reproduces the simulator's
estimate and alarms bit for bit (tests/test_diagnose.py). With a momentum observer, a
``ContactObserver`` takes each sample first, the summary's ``diagnosis`` tells a sensor
fault from a contact, and the estimate learns only from a sensor fault.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.series import Series
from ..model.robot import Robot
from ..model.sensor import SensorConfig, SensorModel
from ..observers.momentum_observer import ContactObserver
from ..observers.momentum_params import DIAGNOSES, MomentumConfig, paper_outcome
from ..observers.pi_observer import FaultObserver
from ..observers.pi_params import ObserverConfig
from .schema import LogData
from .setup_check import check_setup

__all__ = ["DIAGNOSIS_SERIES", "Diagnosis", "diagnose"]

# recorded per sample (the simulator's series are declared the same way, fdi.core.series)
DIAGNOSIS_SERIES: tuple[Series, ...] = (
    Series("t", "", "s", "sample time"),
    Series("f", "m", "N, N m", "the force the observer took: the reading in the task axes"),
    Series("residual", "", "rad, rad/s", "the observer's residual ||e_x||"),
    Series("threshold", "", "rad, rad/s", "detection threshold"),
    Series("dead_zone", "", "rad, rad/s", "dead-zone threshold epsilon(t)"),
    Series("w", "m", "N, N m", "fault estimate"),
    Series("alarm", "", "", "the alarm has latched", True),
    Series("valid", "", "", "the sample was finite and taken", True),
    Series("gap", "", "", "the observer re-synchronised after a gap", True),
    Series("sensor_ok", "", "", "the sensor-health flag", True),
    Series(
        "momentum_ratio",
        "",
        "",
        "the momentum observer's largest residual over its bound (0 without one)",
    ),
    Series(
        "diagnosis",
        "",
        "",
        "the diagnosis held at this sample: 0 none, 1 sensor fault, 2 contact, 3 ambiguous",
    ),
)


@dataclasses.dataclass
class Diagnosis:
    """The diagnosis of one log. series: DIAGNOSIS_SERIES by name, first axis time;
    summary: what summary.json holds; completed: False when interrupted."""

    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    completed: bool = True


def _runs(flags: np.ndarray) -> int:
    """The number of runs of True in a boolean series."""
    return int(np.sum(flags[1:] & ~flags[:-1]) + (1 if len(flags) and flags[0] else 0))


def diagnose(
    log: LogData,
    robot: Robot,
    observer: ObserverConfig | FaultObserver,
    sensor: SensorConfig | None = None,
    *,
    progress: Callable[[int], None] | None = None,
    axis_names: list[str] | None = None,
    momentum: MomentumConfig | None = None,
    torque: str = "total",
) -> Diagnosis:
    """Run the observer over ``log``; ``observer`` a config, or an observer to continue.

    progress: called with the number of samples done, every 1000 samples. A Ctrl-C stops
    the run and returns what was done, with ``completed`` False. momentum: a momentum
    observer's config, run before it on each sample to tell a sensor fault from a contact
    (docs/contact.md): the estimate learns only from a sample it explains as a sensor
    fault (``ContactEstimate.may_adapt``). The summary's ``setup`` block is
    ``fdi.logs.setup_check.check_setup`` over the samples before the first alarm (torque:
    the log's declared convention, whose alternative it tries).
    """
    obs = observer if isinstance(observer, FaultObserver) else FaultObserver(robot, observer)
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1.0e-3
    policy = obs.cfg.stream  # both observers judge a sample alike
    contact = None if momentum is None else ContactObserver(robot, momentum, period, policy)
    if contact is not None:  # its record of the declarations is the one reported
        obs.check_declarations = False
    model = SensorModel(robot, sensor or SensorConfig())
    if tuple(log.columns) != tuple(model.columns):
        raise ValueError(f"log columns {log.columns} are not the sensor's {model.columns}")
    N, m = len(log.t), robot.m
    rec = {s.name: np.zeros((N, m) if s.size == "m" else N) for s in DIAGNOSIS_SERIES}
    done, completed = 0, True
    try:
        for k in range(N):
            q = log.q[k]
            f = model.to_task(q, log.wrench[k])
            t, v, tau = log.t[k], log.v[k], log.tau[k - 1] if k else None
            # the momentum observer first: the estimate learns only from a sensor fault
            c = None if contact is None else contact.update(t, q, v, tau, f)
            e = obs.update(t, q, v, tau, f, may_adapt=c is None or c.may_adapt)
            rec["t"][k], rec["f"][k] = t, f
            rec["residual"][k], rec["threshold"][k] = e.residual, e.threshold
            rec["dead_zone"][k], rec["w"][k] = e.dead_zone, e.w
            rec["alarm"][k], rec["valid"][k] = e.alarm, e.valid
            rec["gap"][k], rec["sensor_ok"][k] = e.gap, e.sensor_ok
            if c is not None:
                rec["momentum_ratio"][k] = c.ratio
                rec["diagnosis"][k] = DIAGNOSES.index(c.held)
            done = k + 1
            if progress is not None and done % 1000 == 0:
                progress(done)
    except KeyboardInterrupt:
        completed = False
    series = {
        s.name: rec[s.name][:done].astype(bool) if s.boolean else rec[s.name][:done]
        for s in DIAGNOSIS_SERIES
    }
    summary = _summary(obs, series, log, axis_names, completed)
    if contact is not None:
        summary |= contact.outcome().summary_fields()
        summary["declarations"] = contact.declarations()
    else:  # the paper's: every alarm is a sensor fault
        summary |= paper_outcome(obs.detection_time if obs.alarm else None).summary_fields()
        summary["declarations"] = obs.declarations()
    alarms = [x for x in (obs.detection_time, summary.get("diagnosis_time")) if x is not None]
    if done:
        head = log._replace(
            t=log.t[:done], q=log.q[:done], v=log.v[:done], tau=log.tau[:done],
            wrench=log.wrench[:done],
        )  # fmt: skip
        try:
            first = min(alarms, default=None)
            sensor_cfg = sensor or SensorConfig()
            summary["setup"] = check_setup(
                robot, obs.cfg, sensor_cfg, head, momentum, torque, first
            )
        except KeyboardInterrupt:  # the diagnosis is kept without it
            summary["setup"], completed = None, False
            summary["completed"] = False
    return Diagnosis(series, summary, completed)


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _summary(
    obs: FaultObserver,
    s: dict[str, np.ndarray],
    log: LogData,
    axis_names: list[str] | None,
    completed: bool,
) -> dict[str, Any]:
    t = s["t"]
    valid = s["valid"]
    det = obs.detection_time
    # how close the healthy part came to an alarm: the samples before it latched, less those
    # the observer re-synchronised on (the first, and after a gap: their residual is zero by
    # construction, not a measurement), so that an alarm on the first sample it could judge
    # leaves no ratio (None), not 0
    ok = valid & np.isfinite(s["residual"]) & (t < det if det is not None else True)
    ok &= ~s["gap"]
    if np.any(valid):
        ok[np.argmax(valid)] = False
    ratio = s["residual"][ok] / np.maximum(s["threshold"][ok], 1e-300)
    period = np.diff(t)
    names = axis_names or obs.robot.axis_names
    w = obs.state.w.tolist()
    return {
        "log": log.source,
        "samples": len(t),
        "completed": completed,
        "duration": float(t[-1] - t[0]) if len(t) else 0.0,
        "period_median": float(np.median(period)) if len(period) else None,
        # the stamps about the period's ticks (LogConfig.clock): NaN for a log not read
        # from a file or a bag
        "stamp_jitter_rms": _finite_or_none(log.jitter[0]),
        "stamp_jitter_max": _finite_or_none(log.jitter[1]),
        "period_max": float(period.max()) if len(period) else None,
        "detected": obs.alarm,
        "detection_time": obs.detection_time,
        "isolated_axes": [n for n, x in zip(names, obs.state.isolated, strict=True) if x > 0],
        "fault_estimate_final": w,  # in the task axes' order, as the simulator's
        "residual_ratio_max_before_alarm": float(ratio.max()) if len(ratio) else None,
        "invalid_samples": int(np.sum(~valid)),
        "gaps": int(np.sum(s["gap"])),
        "sensor_unhealthy_runs": _runs(~s["sensor_ok"]),
        "sensor_ok_final": obs.sensor_ok,
        "first_invalid_time": float(t[~valid][0]) if np.any(~valid) else None,
        "first_gap_time": float(t[s["gap"]][0]) if np.any(s["gap"]) else None,
        "max_gap": obs.cfg.stream.max_gap,
    }
