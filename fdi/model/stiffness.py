"""The arm's fastest time scale under joint friction, and the RK4 substeps it needs.

Friction linearised about v = 0 acts like a damping F_i + f_C,i / v_c on joint i, whose
rate is that damping times (M^-1)_ii. Classical RK4 at step h is stable for h lambda <
2.785 on a real negative eigenvalue -lambda; beyond, the simulated friction chatters and
results depend on the step (docs/arms.md, "Time scale of the plant"). The plant
(``fdi.world.plant``), fdi-robots and fdi-init all read it from here.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .robot import Robot

__all__ = ["RK4_LIMIT", "SEMI_IMPLICIT_LIMIT", "Stiffness", "declared_stiffness", "stiffness"]

# classical RK4 is stable for h lambda < 2.785 on a real negative eigenvalue -lambda
RK4_LIMIT = 2.785
# semi-implicit (symplectic) Euler: v+ = v (1 - h lambda), stable for h lambda < 2
SEMI_IMPLICIT_LIMIT = 2.0


class Stiffness(NamedTuple):
    """The plant's fastest time scale at one posture, and the RK4 substeps it needs."""

    rate: float  # lambda of the stiffest joint [1/s]
    joint: str  # its name
    substeps: int  # substeps per period that keep h lambda under RK4_LIMIT (with 20 % margin)


def stiffness(
    robot: Robot,
    coulomb: np.ndarray,
    coulomb_velocity: float,
    q: np.ndarray,
    dt: float,
    limit: float = RK4_LIMIT,
) -> Stiffness:
    """The stiffest joint of the arm at q (nq,) under a Coulomb friction of magnitude
    ``coulomb`` (n,) [N m], regularised over ``coulomb_velocity`` [rad/s], and the URDF's
    viscous damping, at the period dt [s]; limit: the integrator's h lambda bound
    (``RK4_LIMIT``, ``SEMI_IMPLICIT_LIMIT``)."""
    M = robot.mass_matrix(q)
    minv = np.diag(np.linalg.inv(0.5 * (M + M.T)))
    rates = minv * (np.asarray(coulomb, dtype=float) / coulomb_velocity + robot.damping)
    i = int(np.argmax(rates))
    need = max(1, int(np.ceil(1.2 * rates[i] * dt / limit)))
    joint = next(
        robot.model.names[j]
        for j in range(1, robot.model.njoints)
        if robot.model.joints[j].idx_v <= i < robot.model.joints[j].idx_v + robot.model.joints[j].nv
    )
    return Stiffness(float(rates[i]), joint, need)


def declared_stiffness(robot: Robot, share: float, q: np.ndarray, dt: float) -> Stiffness:
    """``stiffness`` under a declared Coulomb friction of ``share`` of each joint's effort
    limit, regularised over 0.01 rad/s (what fdi-robots and fdi-init declare)."""
    return stiffness(robot, share * robot.effort_limits, 0.01, q, dt)
