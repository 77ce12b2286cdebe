"""The metrics of a run, accumulated sample by sample, and its typed summary.

``metrics_step`` updates an accumulator (a float array) at every sample, so a run needs
no recorded series to be summarised (batches record none), and ``Summary.build`` turns the
accumulator into the typed summary that summary.json holds. Each metric's definition is
in docs/series.md ("Summary").
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from ..core.clock import time_of
from ..core.jit import subkernel
from ..observers.momentum_params import MomentumOutcome, paper_outcome

__all__ = ["MetricsParams", "Summary", "metrics_params", "metrics_step", "new_accumulator"]

# accumulator entries; then max |tau| (n,), w (m,) and the true fault (m,) at the last sample,
# and the interaction force at the last sample (m,)
(
    FALSE_ALARMS,
    EXCEED_PREV,
    MAX_RATIO,
    MAX_W_BEFORE,
    XI2_AFTER,
    N_AFTER,
    XI_MAX,
    LAST_BAD,
    FIRST_AFTER,
    LAST_OK,
    SINGULAR,
    LIMIT,
    SAMPLES,
    XI_FINAL,
    FORCE_RATE,
) = range(15)
HEAD = 16


class MetricsParams(NamedTuple):
    onset: float  # fault onset [s]
    faulty: bool  # the scenario has the fault
    detection_start: float  # the alarm is armed from here [s]
    settle_band: np.ndarray  # (m,) |w - fault| band for 'settled'; empty: not a bias fault
    lower: np.ndarray  # (nq,) joint limits; -inf / inf where none
    upper: np.ndarray  # (nq,)


def metrics_params(
    onset: float,
    faulty: bool,
    detection_start: float,
    bias: np.ndarray | None,
    lower: np.ndarray,
    upper: np.ndarray,
) -> MetricsParams:
    band = np.zeros(0) if bias is None else 0.02 * np.abs(np.asarray(bias, dtype=float))
    return MetricsParams(
        float(onset),
        bool(faulty),
        float(detection_start),
        band,
        np.array(lower, dtype=float),
        np.array(upper, dtype=float),
    )


def new_accumulator(n: int, m: int) -> np.ndarray:
    acc = np.zeros(HEAD + n + 3 * m)
    acc[LAST_BAD] = acc[FIRST_AFTER] = -1.0
    return acc


@subkernel
def metrics_step(
    P: MetricsParams,
    acc: np.ndarray,
    k: int,
    t: float,
    residual: float,
    threshold: float,
    w: np.ndarray,
    fault_true: np.ndarray,
    xi_true: np.ndarray,
    singular: bool,
    tau: np.ndarray,
    q: np.ndarray,
    f_true: np.ndarray,
    dt: float,
) -> None:
    """Fold sample k (time t) into the accumulator; f_true (m,): the interaction force."""
    n, m = tau.shape[0], w.shape[0]
    before = t < P.onset if P.faulty else True
    after = t >= P.onset
    exceed = residual > threshold and t >= P.detection_start
    if exceed and acc[EXCEED_PREV] == 0.0 and before:
        acc[FALSE_ALARMS] += 1.0  # a rising edge of the exceedance before the fault
    acc[EXCEED_PREV] = 1.0 if exceed else 0.0
    x2 = 0.0
    for i in range(m):
        x2 += xi_true[i] * xi_true[i]
    xi = math.sqrt(x2)
    if before:
        acc[MAX_RATIO] = max(acc[MAX_RATIO], residual / max(threshold, 1e-300))
        ww = 0.0
        for i in range(m):
            ww += w[i] * w[i]
        acc[MAX_W_BEFORE] = max(acc[MAX_W_BEFORE], math.sqrt(ww))
    if after:
        acc[XI2_AFTER] += x2
        acc[N_AFTER] += 1.0
        if acc[FIRST_AFTER] < 0.0:
            acc[FIRST_AFTER] = k
    acc[XI_MAX] = max(acc[XI_MAX], xi)
    if P.faulty and P.settle_band.shape[0] == m:
        ok = after
        for i in range(m):
            if abs(w[i] - fault_true[i]) > P.settle_band[i]:
                ok = False
        if after and not ok:
            acc[LAST_BAD] = k
        acc[LAST_OK] = 1.0 if ok else 0.0
    if singular:
        acc[SINGULAR] += 1.0
    for i in range(q.shape[0]):
        if q[i] < P.lower[i] or q[i] > P.upper[i]:
            acc[LIMIT] += 1.0
            break
    for i in range(n):
        acc[HEAD + i] = max(acc[HEAD + i], abs(tau[i]))
    last = HEAD + n + 2 * m
    for i in range(m):
        acc[HEAD + n + i] = w[i]
        acc[HEAD + n + m + i] = fault_true[i]
        if k > 0:  # the largest rate of the force seen: the sampled-data bound assumes one
            acc[FORCE_RATE] = max(acc[FORCE_RATE], abs(f_true[i] - acc[last + i]) / dt)
        acc[last + i] = f_true[i]
    acc[XI_FINAL] = xi
    acc[SAMPLES] = k + 1


@dataclasses.dataclass(frozen=True)
class Summary:
    """The metrics of one run; ``to_dict`` gives summary.json's entry (None where a metric
    does not apply). Times in s, forces in N (N m on rotation entries), errors in m."""

    fault_onset: float | None
    fault_kind: str | None
    detected: bool
    detection_time: float | None
    detection_delay: float | None
    false_alarms: int
    isolated_axes: list[str]
    fault_true_final: list[float]
    fault_estimate_final: list[float]
    identification_error_final: float | None
    impedance_error_final: float | None
    identification_settling_time: float | None
    max_estimate_norm_before_fault: float
    max_residual_over_threshold_before_fault: float
    impedance_error_rms_after_fault: float | None
    impedance_error_max: float | None
    singular_steps: int
    joint_limit_violations: int
    max_force_rate: float
    max_abs_torque: list[float] | None
    samples: int
    wall_time_s: float
    realtime_factor: float | None
    completed: bool
    engine: str
    # none, sensor_fault, contact or ambiguous (fdi.observers.momentum_params): the first
    # the run held and when it began [s], the one held at the end, every change
    diagnosis: str = "none"
    diagnosis_time: float | None = None
    diagnosis_final: str = "none"
    diagnosis_changes: list[tuple[float, str]] = dataclasses.field(default_factory=list)
    contact_link: str | None = None  # the best link of the last contact
    contact_links: list[str] = dataclasses.field(default_factory=list)  # consistent with it
    # each declaration against the data (fdi.observers.declarations); None without the
    # momentum observer
    declarations: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def build(
        cls,
        acc: np.ndarray,
        *,
        n: int,
        m: int,
        dt: float,
        rate: float,
        onset: float,
        faulty: bool,
        fault_kind: str,
        detection_time: float,
        isolated: np.ndarray,
        axis_names: list[str],
        wall: float,
        completed: bool,
        engine: str,
        diagnosis: MomentumOutcome | None = None,
        declarations: dict[str, Any] | None = None,
    ) -> Summary:
        """The summary of a run from its accumulator and its observer's final state."""
        k = int(acc[SAMPLES])
        d = diagnosis if diagnosis is not None else paper_outcome(None)
        det = None if math.isnan(detection_time) else float(detection_time)
        detected = det is not None and faulty and det >= onset
        w = acc[HEAD + n : HEAD + n + m]
        fault = acc[HEAD + n + m : HEAD + n + 2 * m]
        settle = None
        if faulty and k and acc[LAST_OK] == 1.0:
            bad, first = int(acc[LAST_BAD]), int(acc[FIRST_AFTER])
            settle = time_of(bad + 1 if bad >= 0 else first, dt, rate)
        t_end = time_of(k - 1, dt, rate)
        return cls(
            fault_onset=onset if faulty else None,
            fault_kind=fault_kind if faulty else None,
            detected=bool(detected),
            detection_time=det if detected else None,
            detection_delay=det - onset if detected and det is not None else None,
            false_alarms=int(acc[FALSE_ALARMS]),
            isolated_axes=[axis_names[i] for i in range(m) if isolated[i]],
            fault_true_final=fault.tolist() if k else [],
            fault_estimate_final=w.tolist() if k else [],
            identification_error_final=float(np.linalg.norm(fault - w)) if k else None,
            impedance_error_final=float(acc[XI_FINAL]) if k else None,
            identification_settling_time=settle,
            max_estimate_norm_before_fault=float(acc[MAX_W_BEFORE]),
            max_residual_over_threshold_before_fault=float(acc[MAX_RATIO]),
            impedance_error_rms_after_fault=math.sqrt(acc[XI2_AFTER] / acc[N_AFTER])
            if acc[N_AFTER]
            else None,
            impedance_error_max=float(acc[XI_MAX]) if k else None,
            singular_steps=int(acc[SINGULAR]),
            joint_limit_violations=int(acc[LIMIT]),
            max_force_rate=float(acc[FORCE_RATE]),
            max_abs_torque=acc[HEAD : HEAD + n].tolist() if k else None,
            samples=k,
            wall_time_s=float(wall),
            realtime_factor=t_end / wall if k > 1 and wall > 0 else None,
            completed=bool(completed),
            engine=engine,
            **d.summary_fields(),
            declarations=declarations,
        )
