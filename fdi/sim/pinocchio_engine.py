"""The reference engine: the same control step as the compiled engine, in a Python loop,
with Pinocchio computing the model terms and integrating the plant (``fdi.world.plant.Plant``).

It runs any arm Pinocchio loads, including joints the compiled rigid-body kernel does not
handle, and it is the oracle the compiled engine is tested against: identical alarms,
detection times and isolation, series within 1e-10 (``tests/test_engine.py``).
"""

from __future__ import annotations

import numpy as np

from ..core.clock import time_of
from ..model.robot import Robot
from ..world.pinocchio_plant import Plant
from .loop import control_step
from .run import NON_FINITE, Run

__all__ = ["advance_reference"]


def advance_reference(R: Run, k_end: int, robot: Robot, plant: Plant) -> None:
    """Run samples status[0] .. k_end - 1 of R (or until the run fails or ends).

    robot: the nominal arm (its Pinocchio terms feed the control step); plant: the true arm.
    """
    P = R.params
    dt, steps = P.dt, P.steps
    q, v = R.q.copy(), R.v.copy()
    noisy_v = R.velocity_noise.shape[0] > 0
    force = (P.force_code, P.force_p, P.force_state)
    k = int(R.status[0])
    try:
        while k < k_end and k < steps:
            t = time_of(k, P.dt, P.rate)
            vm = v + P.velocity_noise_std * R.velocity_noise[k] if noisy_v else v.copy()
            R.v_meas[:] = vm
            T = robot.terms(q, vm, joints=R.terms.Jj.shape[0] > 0)
            dq = robot.difference(R.q_prev, q) if k > 0 else R.dq
            dq_post = robot.difference(q, R.posture) if P.ctrl.redundant else R.dq_posture
            control_step(
                P, R.state, T, k, q, v, vm, dq, dq_post, R.force_noise, R.fault_noise, R.rec
            )
            k += 1
            if k == steps:
                break
            R.q_prev[:] = q
            tau = R.state.ctrl.tau
            q, v = plant.step(t, q, v, tau, dt, force)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                R.status[1], R.status[2] = NON_FINITE, t + dt
                R.status[3] = float(np.abs(tau).max())
                break
    finally:
        R.q[:], R.v[:] = q, v
        R.status[0] = k
