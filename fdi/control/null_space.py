"""The controller's null-space posture gains for a redundant arm (n > m), designed from the
arm: stiff enough that the declared joint friction cannot hold the self-motion far from
the posture (docs/arms.md)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.errors import DesignError
from ..model.robot import Robot

__all__ = ["NullSpaceGains", "design_null_space"]


class NullSpaceGains(NamedTuple):
    """The null-space posture gains of the controller (``controller.null_space``).

    stiffness [1/s^2], damping [1/s] (critical, 2 sqrt(stiffness)); deviation [rad]: the
    farthest the declared friction can hold the self-motion from the posture at that
    stiffness; mass [kg m^2]: the lightest inertia of a self-motion at the posture."""

    stiffness: float
    damping: float
    deviation: float
    mass: float


def design_null_space(
    robot: Robot,
    q: np.ndarray,
    torque_bound: np.ndarray,
    deviation: float = 0.02,
    max_frequency: float = 50.0,
    min_stiffness: float = 25.0,
) -> NullSpaceGains:
    """Posture stiffness k such that joint friction up to ``torque_bound`` (n,) [N m]
    cannot hold the self-motion more than ``deviation`` [rad] from the posture q.

    A self-motion along a unit vector u of null(J) meets the spring's torque k d u^T M u at
    a distance d and a friction torque of at most sum_i |u_i| tau_i <= |tau|; the spring
    wins beyond d = |tau| / (k lambda_min(N^T M N)), N an orthonormal basis of null(J). So
    k = |tau| / (lambda_min deviation), kept within [min_stiffness, max_frequency^2]: the
    cap keeps the self-motion no faster than the impedance's inner loop (50 rad/s, Kp =
    2500 Md). With the shipped 25 1/s^2, SO-101's friction held its elbow 0.7 rad off the
    posture and past a limit after a fault (docs/arms.md)."""
    n, m = robot.nv, robot.m
    if n <= m:
        raise DesignError(f"no null space: the arm has nv={n} joints for m={m} task axes")
    tau = np.asarray(torque_bound, dtype=float)
    if tau.shape != (n,) or not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise DesignError(
            f"torque_bound: got {tau.tolist()!r}, expected {n} finite numbers >= 0 [N m]"
        )
    for name, x in (("deviation", deviation), ("max_frequency", max_frequency)):
        if not (np.isfinite(x) and x > 0):
            raise DesignError(f"{name}: got {x!r}, expected a number > 0")
    if not (np.isfinite(min_stiffness) and 0 <= min_stiffness <= max_frequency**2):
        raise DesignError(
            f"min_stiffness: got {min_stiffness!r}, expected a number in [0, max_frequency^2 = "
            f"{max_frequency**2:g}] [1/s^2]"
        )
    T = robot.terms(q, np.zeros(n))
    _, sv, Vt = np.linalg.svd(T.J)
    if sv.min() <= 1e-9 * max(sv.max(), 1e-300):
        raise DesignError(f"J is singular at the posture (singular values {sv.tolist()})")
    N = Vt[m:].T  # (n, n - m)
    mass = float(np.linalg.eigvalsh(N.T @ T.M @ N).min())
    norm = float(np.linalg.norm(tau))
    k = float(np.clip(norm / (mass * deviation), min_stiffness, max_frequency**2))
    return NullSpaceGains(k, 2.0 * math.sqrt(k), norm / (mass * k), mass)
