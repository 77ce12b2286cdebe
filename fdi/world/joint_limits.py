"""The true arm's position limits: a stiff one-sided spring-damper at each bounded joint.

A joint past its limit by ``pen`` feels the torque -max(0, k pen + d v_in), v_in the speed
further into the stop: it only pushes out (no sticking), and is zero inside the range.
The stop is an inelastic contact (critically damped) as stiff as the integrator allows:
its natural frequency against the joint's apparent inertia 1 / (M^-1)_jj at the initial
posture is ``OMEGA_STEP`` / h for an integration step h, a fifth of RK4's stability
limit on the real axis (2.78), so that the stop adds no substeps. On the Panda at 1 kHz a
stop holding 12 N m sinks about 0.1 mrad into the limit (docs/model.md, "Joint limits").

``limit_torque`` is shared by the compiled plant and the Pinocchio reference plant.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.jit import as_array, kernel
from ..model.robot import Robot

__all__ = ["OMEGA_STEP", "JointStops", "joint_stops", "limit_torque", "no_stops"]

OMEGA_STEP = 0.5  # the stop's natural frequency times the integration step
DAMPING_RATIO = 1.0  # critically damped: a stop absorbs the impact (inelastic)


class JointStops(NamedTuple):
    """The stops as the kernel reads them; joints without limits have coordinate -1."""

    coordinate: np.ndarray  # (n,) the joint's coordinate in q, or -1 (unbounded or off)
    lower: np.ndarray  # (n,) [rad or m]
    upper: np.ndarray  # (n,)
    stiffness: np.ndarray  # (n,) k [N m/rad or N/m]
    damping: np.ndarray  # (n,) d [N m s/rad or N s/m]


def no_stops(n: int) -> JointStops:
    """No joint has a stop (``plant.joint_limits: false``, or an arm without limits)."""
    z = np.zeros(n)
    return JointStops(np.full(n, -1, dtype=np.int64), z, z.copy(), z.copy(), z.copy())


def joint_stops(robot: Robot, q0: np.ndarray, h: float) -> JointStops:
    """The stops of ``robot`` (the true arm) for an integration step h [s], their
    stiffness set from the apparent inertias at q0 (nq,)."""
    n = robot.nv
    index = np.full(n, -1, dtype=np.int64)
    lower, upper = np.zeros(n), np.zeros(n)
    lo, hi = robot.limits  # (nq,), infinite where a joint has none
    for j in robot.model.joints[1:]:
        if j.nq == 1 and j.nv == 1 and np.isfinite(lo[j.idx_q]) and np.isfinite(hi[j.idx_q]):
            index[j.idx_v] = j.idx_q
            lower[j.idx_v], upper[j.idx_v] = lo[j.idx_q], hi[j.idx_q]
    inertia = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q0)))  # (n,) apparent
    omega = OMEGA_STEP / h
    k = np.where(index >= 0, inertia * omega**2, 0.0)
    d = np.where(index >= 0, 2.0 * DAMPING_RATIO * omega * inertia, 0.0)
    return JointStops(index, as_array(lower), as_array(upper), as_array(k), as_array(d))


@kernel
def limit_torque(L: JointStops, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> bool:
    """Add the stops' torques (n,) [N m] to out; True if some joint is past a limit."""
    touching = False
    for j in range(v.shape[0]):
        i = L.coordinate[j]
        if i < 0:
            continue
        if q[i] > L.upper[j]:
            r = L.stiffness[j] * (q[i] - L.upper[j]) + L.damping[j] * v[j]
            touching = True
            if r > 0.0:
                out[j] -= r
        elif q[i] < L.lower[j]:
            r = L.stiffness[j] * (L.lower[j] - q[i]) - L.damping[j] * v[j]
            touching = True
            if r > 0.0:
                out[j] += r
    return touching
