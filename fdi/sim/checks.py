"""What a run says about itself: before it starts (too few RK4 substeps for a stiff joint),
when it diverges (the likely cause its config and state point to), and once the
experiment is done (``run_warnings``): accommodation that made things worse, a joint that
left its limits, an estimate stuck at the fault set's bound, a fault never detected, a
fault too small to be seen at this posture. ``fdi-sim`` prints each warning as one line
and lists them in summary.json (``warnings``).

The fault-size check is the force equivalent of the declared torque uncertainty at the
tool: a bias f along the unit direction u puts J^T u f on the joints, and the observer
cannot tell it from the declared unknown torques while |J^T u f|_i <= tau_bar_i on every
joint i, that is, while f <= min_i tau_bar_i / |(J^T u)_i| (``Robot.force_equivalent``).
It is a static bound (no filter, no mass error, no noise), so it is a lower bound on what
a run can detect; ``fdi.minimum_detectable_bias`` measures the real size by simulation.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence

import numpy as np

from ..model.robot import Robot
from ..observers.declarations import exceeded_message
from ..observers.projection import Box
from ..world.faults import Bias
from ..world.names import INTEGRATOR_NAMES
from .experiment import Config
from .run import NON_FINITE, OK, RunResult, RunSetup

__all__ = ["failure", "likely_cause", "run_warnings", "warn_substeps"]

log = logging.getLogger("fdi")


def warn_substeps(setups: Sequence[RunSetup]) -> None:
    """One line for the runs whose plant is integrated with too few substeps."""
    few = [s for s in setups if s.too_few_substeps]
    if not few:
        return
    worst = max(few, key=lambda s: s.stiffness.substeps)
    what = f"{len(few)} of {len(setups)} runs" if len(setups) > 1 else worst.cfg.name
    log.warning(
        "fdi: %s: joint %s is stiff (%.0f 1/s): %d %s substeps per period are too few, it "
        "needs %d; results depend on the step (set plant.substeps: auto)",
        what,
        worst.stiffness.joint,
        worst.stiffness.rate,
        worst.cfg.plant.substeps,
        INTEGRATOR_NAMES[worst.cfg.plant.integrator],
        worst.stiffness.substeps,
    )


def failure(setup: RunSetup) -> str | None:
    """Why the run stopped early, or None if it did not fail."""
    R = setup.run
    if R.status[1] == OK:
        return None
    what = "became non-finite" if R.status[1] == NON_FINITE else "gave a singular mass matrix"
    return (
        f"{setup.scenario}: the state {what} at t = {R.status[2]:.4f} s "
        f"(|tau| max {R.status[3]:.3g} N m); {likely_cause(setup)}"
    )


def likely_cause(setup: RunSetup) -> str:
    """What a diverged run's config and state point to, most telling first."""
    R, cfg = setup.run, setup.cfg
    t, tau_max = float(R.status[2]), float(R.status[3])
    stiff = setup.stiffness
    if setup.too_few_substeps:
        return (
            f"likely the stiff joint {stiff.joint} ({stiff.rate:.0f} 1/s), integrated with "
            f"{cfg.plant.substeps} {INTEGRATOR_NAMES[cfg.plant.integrator]} substeps where it "
            f"needs {stiff.substeps}: set plant.substeps: auto, or lock the joint"
        )
    if setup.scenario != "healthy" and t >= cfg.fault.onset:
        return (
            f"it diverged after the {cfg.fault.kind} fault's onset at {cfg.fault.onset} s: the "
            "controller acts on the faulty reading; check the fault's size against the arm's "
            "(fault.value), and the controller's gains"
        )
    effort = np.asarray(setup.plant_robot.model.effortLimit, dtype=float)
    effort = effort[np.isfinite(effort) & (effort > 0)]
    if len(effort) and tau_max > 10.0 * effort.max():
        return (
            f"the torque reached {tau_max / effort.max():.3g} times the largest effort limit "
            f"({effort.max():.3g} N m): the forces it reacts to (interaction) or the "
            "controller's gains (kp, kv) are too large for this arm at this dt"
        )
    return "likely the controller's gains (kp, kv) against dt: lower them or dt"


def run_warnings(cfg: Config, robot: Robot, results: Mapping[str, RunResult]) -> list[str]:
    """One sentence per thing the user should know about these scenarios' results."""
    out: list[str] = []
    names = robot.axis_names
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
            stops = "on its stops" if cfg.plant.joint_limits else "past them (no stops)"
            out.append(
                f"{name}: a joint reached its position limit in "
                f"{r.summary.joint_limit_violations} samples, {stops} (joint_limit_violations; "
                "the observer holds its estimate there, docs/model.md)"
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
        run = results.get(name)
        if run is not None and run.completed and onset < horizon and not run.summary.detected:
            out.append(
                f"{name}: the fault was never detected in the {horizon - onset:.3g} s after "
                f"its onset at {onset:g} s: it is smaller than what the threshold can see at "
                "this posture under the declared uncertainty (fdi.minimum_detectable_bias "
                "measures that size along any direction)"
            )
    for name, r in results.items():
        for key, entry in (r.summary.declarations or {}).items():
            if entry["exceeded_samples"]:
                out.append(f"{name}: {exceeded_message(key, entry)}")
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
