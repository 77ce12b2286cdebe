"""Observer gain design for any arm: from the arm's sensitivity and a time constant to Gamma.

The paper tuned Lambda and Gamma "by trial and error" for one arm (Section 5.2). With Lambda
fast against the estimation, the velocity error settles at e_v = Lambda_v^-1 M^-1 J^T e_w
(Eq. 19 with de_v/dt = 0), and the update (17) becomes

    de_w/dt = -Gamma S e_w,    S = J M^-1 Lambda_v^-1 M^-1 J^T    (m, m)

Gamma = S^-1 / tau makes that de_w/dt = -e_w / tau: every fault direction settles with the
time constant tau, along a straight line, so a dead zone that stops adaptation early leaves a
partial estimate that points the right way. Its gain along the weakest direction is cond(S)
times the strongest, though, and it amplifies every residual that is not the fault (noise,
sampling, model error) as much; so S is regularised by rho times its largest eigenvalue,
which caps that amplification at 1 / rho and slows only the directions weaker than
rho s_max. docs/arms.md walks through it and the measurements behind rho = 0.05.

The controller's null-space posture gains come from the arm too:
``fdi.control.null_space``.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import DesignError
from ..model.robot import Robot

__all__ = [
    "design_gamma",
    "design_lambda",
    "estimation_sensitivity",
    "implied_time_constants",
]


def estimation_sensitivity(robot: Robot, q: np.ndarray, lambda_v: np.ndarray) -> np.ndarray:
    """S = J M^-1 Lambda_v^-1 M^-1 J^T at q, (m, m) [1/(kg^2 s)]; lambda_v (n,) [1/s]."""
    T = robot.terms(q, np.zeros(robot.nv))
    MJt = T.Minv @ T.J.T  # (n, m)
    S = MJt.T @ (MJt / np.asarray(lambda_v, dtype=float)[:, None])
    return 0.5 * (S + S.T)


def design_lambda(robot: Robot, q: np.ndarray, minimum: float, dt: float) -> np.ndarray:
    """Diagonal of Lambda (2n,) [1/s]: each joint's weight in S, |b_i|^2 / lambda_i with b_i
    the i-th row of M^-1 J^T, is kept from exceeding the median joint's.

    lambda_i = minimum * max(1, |b_i|^2 / median_j |b_j|^2), capped at 30 / dt (the exact
    discretisation is stable at any lambda dt; beyond 30 the estimate is the measurement). A
    light joint (a wrist) otherwise dominates S and makes it ill-conditioned: on the UR10 of
    docs/arms.md, cond(S) falls from 13413 to 139. Position and velocity components share it.
    """
    if not (np.isfinite(minimum) and minimum > 0):
        raise DesignError(f"minimum: got {minimum!r}, expected a number > 0 [1/s]")
    T = robot.terms(q, np.zeros(robot.nv))
    rows = np.sum((T.Minv @ T.J.T) ** 2, axis=1)  # (n,) |b_i|^2
    lam = minimum * np.maximum(1.0, rows / np.median(rows))
    lam = np.minimum(lam, max(minimum, 30.0 / dt))
    return np.concatenate([lam, lam])


def design_gamma(
    robot: Robot,
    q: np.ndarray,
    lambda_v: np.ndarray,
    time_constant: float,
    regularization: float = 0.05,
) -> np.ndarray:
    """Gamma = (S + rho s_max I)^-1 / tau, (m, m), symmetric positive definite: the fault
    estimate settles with time constant tau [s] at the posture q along every direction whose
    sensitivity exceeds rho s_max (rho = ``regularization``)."""
    if not (np.isfinite(time_constant) and time_constant > 0):
        raise DesignError(f"time_constant: got {time_constant!r}, expected a number > 0 [s]")
    if not (np.isfinite(regularization) and regularization >= 0):
        raise DesignError(f"regularization: got {regularization!r}, expected a number >= 0")
    S = estimation_sensitivity(robot, q, lambda_v)
    eig = np.linalg.eigvalsh(S)
    if eig.min() <= 1e-12 * max(eig.max(), 1e-300) and regularization == 0:
        raise DesignError(
            "the fault is not observable at the posture (eigenvalues of S "
            f"{eig.tolist()}); move away from the singularity or regularise"
        )
    G = np.linalg.inv(S + regularization * eig.max() * np.eye(len(S))) / time_constant
    return 0.5 * (G + G.T)


def implied_time_constants(
    robot: Robot, q: np.ndarray, lambda_v: np.ndarray, gamma: np.ndarray
) -> np.ndarray:
    """Time constants [s] of de_w/dt = -Gamma S e_w for given gains, slowest first; inf
    along a direction the estimate does not move (S singular at q)."""
    S = estimation_sensitivity(robot, q, lambda_v)
    rates = np.linalg.eigvals(np.asarray(gamma) @ S).real
    with np.errstate(divide="ignore"):
        return np.sort(np.where(rates == 0.0, np.inf, 1.0 / rates))[::-1]
