"""The MuJoCo engine: fdi's compiled samples (model terms, observers, controller: the
compiled engine's loop, ``fdi.sim.compiled_engine.packed_entry``, one sample per call) in a Python
loop against MuJoCo's integration of the arm (``fdi.world.mujoco_plant``), which also
reads the wrist force.

It is what a user validating a config on a simulator fdi did not write would run: the same
outputs as the other engines (series, summary, figures), another plant.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..core.clock import time_of
from ..core.jit import entry_point
from ..core.record_address import Packed
from ..world.mujoco_model import model_agreement
from ..world.mujoco_plant import MujocoPlant
from .compiled_engine import packed_entry
from .run import NON_FINITE, OK, Run, RunSetup

__all__ = ["advance_mujoco", "mujoco_plant"]

log = logging.getLogger("fdi")
_described: set[tuple[str, str]] = set()  # (MJCF, arm): said once a process, not per scenario


def mujoco_plant(setup: RunSetup) -> MujocoPlant:
    """The MuJoCo plant of a run set up for the MuJoCo engine, at the run's state."""
    R, P = setup.run, setup.run.params
    force = (P.force_code, P.force_p, P.force_state)
    plant = MujocoPlant(setup.plant_robot, setup.cfg.plant, R.plant, force, P.dt, R.q, R.v)
    mjcf = setup.cfg.plant.mujoco.mjcf
    if mjcf is not None and (str(mjcf), setup.robot.name) not in _described:
        _described.add((str(mjcf), setup.robot.name))
        describe_user_model(setup, plant)
    return plant


def describe_user_model(setup: RunSetup, plant: MujocoPlant) -> None:
    """One line on how a user's MJCF differs from the URDF the observer models: the joints
    it welded, and its mass matrix and gravity against Pinocchio's (``model_agreement``)."""
    a = model_agreement(setup.plant_robot, plant.arm)
    mjcf = setup.cfg.plant.mujoco.mjcf
    welded = plant.arm.locked
    log.warning(
        "fdi: plant.mjcf: %s: %sits M and g differ from the URDF's by up to %.3g %% and "
        "%.3g %% of their largest terms (the observer's model is the URDF's)",
        mjcf.name if mjcf is not None else "",
        f"welded {', '.join(welded)} (not in plant.joint_map); " if welded else "",
        100 * a.mass,
        100 * a.gravity,
    )


def advance_mujoco(packed: Packed, k_end: int, plant: MujocoPlant) -> None:
    """Run samples status[0] .. k_end - 1 of the packed run R (or until it fails or ends)
    with the plant's state as the run's (R.q, R.v mirror it after every period). MuJoCo's
    warnings go to fdi's log, once each, not to a MUJOCO_LOG.TXT in the working folder."""
    R: Run = packed.record  # type: ignore[assignment]  # packed from a Run
    # the compiled engine's own loop, which takes one sample of a sensed run per call
    run_sample = packed_entry(packed)
    time_at = entry_point(time_of, 0, R.params.dt, R.params.rate)
    with plant.acting() as said:
        try:
            _advance(R, k_end, plant, run_sample, time_at)
        finally:
            for message in dict.fromkeys(said):
                log.warning("fdi: MuJoCo: %s", message)


def _advance(R: Run, k_end: int, plant: MujocoPlant, run_sample: Any, time_at: Any) -> None:
    P = R.params
    dt, rate, steps = P.dt, P.rate, P.steps
    f_true, tau, status = R.state.f_true, R.state.ctrl.tau, R.status  # written in place
    k = int(status[0])
    try:
        while k < k_end and k < steps:
            t = time_at(k, dt, rate)
            plant.sense(t, f_true)
            run_sample(k + 1)  # sample k, and R.q_prev = R.q; sets status[0] = k + 1
            if status[1] != OK:
                break
            k += 1
            if k == steps:
                break
            ok = plant.step(t, tau, dt)
            R.q[:], R.v[:] = plant.q, plant.v
            if not ok:
                status[1], status[2], status[3] = NON_FINITE, t + dt, float(np.abs(tau).max())
                break
    finally:  # a Ctrl-C keeps the samples done
        status[0] = k
