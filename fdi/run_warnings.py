"""What a finished experiment should tell its user without being asked: accommodation that
made things worse, a joint that left its limits, an estimate stuck at the fault set's
bound, a fault never detected, a fault too small to be seen at this posture. ``fdi-sim``
prints each as one line and lists them in summary.json (``warnings``).

The fault-size check is the force equivalent of the declared torque uncertainty at the
tool: a bias f along the unit direction u puts J^T u f on the joints, and the observer
cannot tell it from the declared unknown torques while |J^T u f|_i <= tau_bar_i on every
joint i, that is, while f <= min_i tau_bar_i / |(J^T u)_i| (``Robot.force_equivalent``).
It is a static bound (no filter, no mass error, no noise), so it is a lower bound on what
a run can detect; ``fdi.minimum_detectable_bias`` measures the real size by simulation.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .faults import Bias
from .projection import Box
from .records import Config
from .robot import Robot
from .sim import RunResult, axis_names

__all__ = ["run_warnings"]


def run_warnings(cfg: Config, robot: Robot, results: Mapping[str, RunResult]) -> list[str]:
    """One sentence per thing the user should know about these scenarios' results."""
    out: list[str] = []
    names = axis_names(robot)
    fault, acc = results.get("fault"), results.get("accommodated")
    if fault is not None and acc is not None and fault.completed and acc.completed:
        e_f = fault.summary.impedance_error_rms_after_fault
        e_a = acc.summary.impedance_error_rms_after_fault
        if e_f is not None and e_a is not None and e_a > e_f:
            out.append(
                f"accommodation made the impedance error worse than none: {1e3 * e_a:.3g} mm "
                f"rms after the fault against {1e3 * e_f:.3g} mm ({e_f / e_a:.2f}x); the "
                "estimate is off (see identification_error_final)"
            )
    for name, r in results.items():
        if r.summary.joint_limit_violations:
            out.append(
                f"{name}: the joints left their limits in {r.summary.joint_limit_violations} "
                "samples (joint_limit_violations)"
            )
    proj = cfg.observer.projection
    if isinstance(proj, Box):
        lo, hi = np.asarray(proj.lower, dtype=float), np.asarray(proj.upper, dtype=float)
        for name, r in results.items():
            w = np.asarray(r.summary.fault_estimate_final, dtype=float)
            at = np.isclose(w, lo, rtol=1e-9, atol=1e-9) | np.isclose(w, hi, rtol=1e-9, atol=1e-9)
            stuck = [names[i] for i in np.flatnonzero(at)]
            if stuck:
                out.append(
                    f"{name}: the estimate ends at the fault set's bound on {', '.join(stuck)} "
                    f"(observer.projection [{lo.min():g}, {hi.max():g}] N): the fault may be "
                    "larger than the set, or the estimate ran off"
                )
    onset, horizon = cfg.fault.onset, cfg.simulation.horizon
    for name in ("fault", "accommodated"):
        r = results.get(name)
        if r is not None and r.completed and onset < horizon and not r.summary.detected:
            out.append(
                f"{name}: the fault was never detected in the {horizon - onset:.3g} s after "
                f"its onset at {onset:g} s: it is smaller than what the threshold can see at "
                "this posture under the declared uncertainty (fdi.minimum_detectable_bias "
                "measures that size along any direction)"
            )
    bias = cfg.fault.value if isinstance(cfg.fault, Bias) else None
    if bias is not None and fault is not None:
        b = np.asarray(bias, dtype=float)
        size = float(np.linalg.norm(b))
        if size > 0:
            u = b / size
            eq = robot.force_equivalent(cfg.simulation.q0, cfg.observer.uncertainty.torque_bound, u)
            if size <= eq:
                out.append(
                    f"the fault ({size:.3g} N) is within the force equivalent of the declared "
                    f"torque uncertainty at the initial posture along its direction ({eq:.3g} N): "
                    "the observer cannot tell it from the declared unknown torques there"
                )
    return out
