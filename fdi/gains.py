"""Observer gain design for any arm: from the arm's sensitivity and a time constant to Gamma.

The paper tuned Lambda and Gamma "by trial and error" for one arm (Section 5.2). With Lambda
fast against the estimation, the velocity error settles at e_v = Lambda_v^-1 M^-1 J^T e_w
(Eq. 19 with de_v/dt = 0), and the update (17) becomes

    de_w/dt = -Gamma S e_w,    S = J M^-1 Lambda_v^-1 M^-1 J^T    (m, m)

The rule used here is diagonal, like the paper's Gamma: Gamma_ii = 1 / (tau S_ii), so that
each task axis, taken alone, is estimated with time constant tau. A full inverse S^-1 / tau
would give every direction tau, but its gain along the weakest direction is cond(S) times
the strongest and amplifies every residual that is not the fault as much: on the paper's arm
cond(S) is about 350 and that design learns friction. The coupled modes that remain are
reported by ``implied_time_constants``. docs/arms.md walks through it.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .robot import Robot

__all__ = ["design_gamma", "estimation_sensitivity", "implied_time_constants"]


def estimation_sensitivity(robot: Robot, q: np.ndarray, lambda_v: np.ndarray) -> np.ndarray:
    """S = J M^-1 Lambda_v^-1 M^-1 J^T at q, (m, m) [1/(kg^2 s)]; lambda_v (n,) [1/s]."""
    T = robot.terms(q, np.zeros(robot.nv))
    MJt = T.Minv @ T.J.T  # (n, m)
    S = MJt.T @ (MJt / np.asarray(lambda_v, dtype=float)[:, None])
    return 0.5 * (S + S.T)


def design_gamma(
    robot: Robot, q: np.ndarray, lambda_v: np.ndarray, time_constant: float
) -> np.ndarray:
    """Diagonal Gamma (m, m) with Gamma_ii = 1 / (tau S_ii): each axis alone settles with
    time constant tau [s] at the posture q."""
    if not (np.isfinite(time_constant) and time_constant > 0):
        raise ConfigError(f"time_constant: got {time_constant!r}, expected a number > 0 [s]")
    d = np.diag(estimation_sensitivity(robot, q, lambda_v))
    if np.any(d <= 1e-12 * max(d.max(), 1e-300)):
        raise ConfigError(
            "observer.gamma.time_constant: a task axis is not observable at the initial "
            f"posture (diagonal of S {d.tolist()}); move away from the singularity"
        )
    return np.diag(1.0 / (time_constant * d))


def implied_time_constants(
    robot: Robot, q: np.ndarray, lambda_v: np.ndarray, gamma: np.ndarray
) -> np.ndarray:
    """Time constants [s] of de_w/dt = -Gamma S e_w for given gains, slowest first."""
    S = estimation_sensitivity(robot, q, lambda_v)
    rates = np.linalg.eigvals(np.asarray(gamma) @ S).real
    return np.sort(1.0 / rates)[::-1]
