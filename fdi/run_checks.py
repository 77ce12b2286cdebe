"""What a run's set-up and its end say about it: too few RK4 substeps for a stiff joint,
and, when a run diverged, the likely cause that its config and state point to."""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from .run import NON_FINITE, OK, RunSetup

__all__ = ["failure", "likely_cause", "warn_substeps"]

log = logging.getLogger("fdi")


def warn_substeps(setups: Sequence[RunSetup]) -> None:
    """One line for the runs whose plant is integrated with too few RK4 substeps."""
    few = [s for s in setups if s.too_few_substeps]
    if not few:
        return
    worst = max(few, key=lambda s: s.stiffness.substeps)
    what = f"{len(few)} of {len(setups)} runs" if len(setups) > 1 else worst.cfg.name
    log.warning(
        "fdi: %s: joint %s is stiff (%.0f 1/s): %d RK4 substeps per period are too few, it "
        "needs %d; results depend on the step (set plant.substeps: auto)",
        what,
        worst.stiffness.joint,
        worst.stiffness.rate,
        worst.cfg.plant.substeps,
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
            f"{cfg.plant.substeps} RK4 substeps where it needs {stiff.substeps}: set "
            "plant.substeps: auto, or lock the joint"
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
