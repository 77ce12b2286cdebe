"""Task-space impedance control, Section 3 (Eqs. 5-11), for any n >= m.

The torque is the inverse-dynamics law of Eq. (9),

    tau = M qdd* + C v + g + F v + J^T f_ff,   J qdd* = a - Jdot v,

with the complementary action of Eq. (10),

    a = ddp_d - ddp_f + Md^-1 [grad U(xi) + Kv dxi],   xi = p_d - p - p_f.

``J qdd* = a - Jdot v`` is solved with one SVD of J: the exact inverse (n == m) or
pseudo-inverse (n > m) while the smallest singular value stays above ``sigma_min``, and
damped least squares below it, with the ``singular`` flag raised. For n > m a joint posture
and damping acceleration is added in the null space of J, so it does not disturb the task.
"""

from __future__ import annotations

import copy
from typing import NamedTuple, Protocol

import numpy as np
from scipy.linalg import expm, lapack

from .config import ControllerConfig
from .robot import Robot, Terms
from .trajectory import Reference

__all__ = [
    "ControlOutput",
    "ImpedanceController",
    "ImpedanceFilter",
    "Potential",
    "QuadraticPotential",
    "SaturatingPotential",
]


class Potential(Protocol):
    """An artificial potential U_p(xi) meeting the three conditions of Section 3."""

    def value(self, xi: np.ndarray) -> float: ...

    def gradient(self, xi: np.ndarray) -> np.ndarray: ...


class QuadraticPotential:
    """U = 1/2 xi^T Kp xi, the paper's choice: grad U = Kp xi (Eq. 11)."""

    def __init__(self, Kp: np.ndarray) -> None:
        self.Kp = np.asarray(Kp, dtype=float)  # (m, m) [N/m]

    def value(self, xi: np.ndarray) -> float:
        return 0.5 * float(xi @ self.Kp @ xi)

    def gradient(self, xi: np.ndarray) -> np.ndarray:
        return self.Kp @ xi


class SaturatingPotential:
    """U = sum_i k_i s^2 log cosh(xi_i / s): grad U = Kp s tanh(xi / s).

    Quadratic for |xi| << s, linear beyond, so the restoring force per axis never exceeds
    k_i s [N]: near a person, a large impedance error cannot turn into a large push.
    Kp must be diagonal. s: saturation length [m].
    """

    def __init__(self, Kp: np.ndarray, saturation: float) -> None:
        self.k = np.diag(np.asarray(Kp, dtype=float)).copy()  # (m,) [N/m]
        self.s = float(saturation)

    def value(self, xi: np.ndarray) -> float:
        s = self.s
        return float(np.sum(self.k * s * s * np.log(np.cosh(xi / s))))

    def gradient(self, xi: np.ndarray) -> np.ndarray:
        return self.k * self.s * np.tanh(xi / self.s)


class ImpedanceFilter:
    """p_f = [Md s^2 + Bd s + Kd]^-1 f kept as its own state (p_f, dp_f).

    The state is advanced by the exact zero-order-hold discretisation of the linear filter,
    so dp_f and ddp_f come from the state, never from differentiating a signal.
    """

    def __init__(self, Md: np.ndarray, Bd: np.ndarray, Kd: np.ndarray, dt: float) -> None:
        m = Md.shape[0]
        self.m = m
        self.dt = dt  # period [s]
        self.Md, self.Bd, self.Kd = (np.asarray(x, dtype=float) for x in (Md, Bd, Kd))
        self.Md_inv = np.linalg.inv(Md)
        A = np.zeros((2 * m, 2 * m))  # continuous state matrix of (p_f, dp_f)
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -self.Md_inv @ np.asarray(Kd, float)
        A[m:, m:] = -self.Md_inv @ np.asarray(Bd, float)
        self._A_acc = A[m:, :].copy()  # (m, 2m): ddp_f = A_acc z + Md^-1 f
        block = np.zeros((3 * m, 3 * m))
        block[: 2 * m, : 2 * m] = A
        block[m : 2 * m, 2 * m :] = self.Md_inv
        e = expm(block * dt)
        self.Ad = e[: 2 * m, : 2 * m]  # (2m, 2m)
        self.Bz = e[: 2 * m, 2 * m :]  # (2m, m)
        self.z = np.zeros(2 * m)  # (p_f, dp_f)

    def reset(self) -> None:
        self.z = np.zeros(2 * self.m)

    @property
    def p(self) -> np.ndarray:
        return self.z[: self.m]

    @property
    def dp(self) -> np.ndarray:
        return self.z[self.m :]

    def ddp(self, f: np.ndarray) -> np.ndarray:
        """ddp_f = Md^-1 (f - Bd dp_f - Kd p_f) for the input f (m,) [N] applied now."""
        return self._A_acc @ self.z + self.Md_inv @ f

    def step(self, f: np.ndarray) -> None:
        """Advance one period with f held (a new array: earlier views stay valid)."""
        self.z = self.Ad @ self.z + self.Bz @ f


class ControlOutput(NamedTuple):
    """One control step. xi is the impedance error the controller sees (its own p_f)."""

    tau: np.ndarray  # (n,) [N m]
    xi: np.ndarray  # (m,) [m]
    dxi: np.ndarray  # (m,) [m/s]
    sigma_min: float  # smallest singular value of J [m]
    singular: bool  # damping was applied
    saturated: bool  # the torque limit clipped tau
    error: np.ndarray  # (m,) p_d - p (rotations: log3(R_d R^T)), before the filter [m, rad]


class ImpedanceController:
    """Eqs. (9)-(11) with an impedance filter, for a Robot with n >= m.

    posture: the null-space target configuration (nq,), used only when n > m.
    """

    def __init__(
        self,
        robot: Robot,
        cfg: ControllerConfig,
        dt: float,
        posture: np.ndarray,
        potential: Potential | None = None,
    ) -> None:
        self.robot = robot
        self.cfg = cfg
        self.filter = ImpedanceFilter(cfg.Md, cfg.Bd, cfg.Kd, dt)
        if potential is None:
            if cfg.potential == "saturating":
                assert cfg.saturation is not None
                potential = SaturatingPotential(cfg.Kp, cfg.saturation)
            else:
                potential = QuadraticPotential(cfg.Kp)
        self.potential = potential
        self.Md_inv = self.filter.Md_inv  # the same M_d
        self._MdKv = self.Md_inv @ cfg.Kv
        self.posture = np.array(posture, dtype=float)
        self._m = robot.m
        self._rot = bool(robot.angular.size)  # rotation entries: errors on SO(3)
        self.redundant = robot.nv > robot.m
        self._eye = np.eye(robot.nv)

    def reset(self) -> None:
        self.filter.reset()

    def copy(self) -> ImpedanceController:
        """An independent controller in the same state (its impedance filter's state)."""
        new = copy.copy(self)
        new.filter = copy.copy(self.filter)
        new.filter.z = self.filter.z.copy()
        return new

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        terms: Terms,
        ref: Reference,
        f_filter: np.ndarray,
        f_feedforward: np.ndarray,
    ) -> ControlOutput:
        """The torque for this period, then advance the impedance filter with f_filter.

        f_filter: force driving the impedance filter (m,) [N]; f_feedforward: force in the
        J^T f term of Eq. (9) (m,) [N]. Both are the measured force, less the fault estimate
        when accommodation is on.
        """
        cfg, flt = self.cfg, self.filter
        J = terms.J
        m = self._m
        z = flt.z
        error = (
            self.robot.task_error(ref.p, ref.R, terms.p, terms.R) if self._rot else ref.p - terms.p
        )
        xi = error - z[:m]  # Eq. (6)
        dxi = ref.dp - J @ v - z[m:]  # Eq. (7)
        # Eq. (10): a = ddp_d - ddp_f + Md^-1 [grad U(xi) + Kv dxi]
        a = ref.ddp - flt.ddp(f_filter) + self.Md_inv @ self.potential.gradient(xi)
        a += self._MdKv @ dxi

        # LAPACK directly: np.linalg.svd's Python wrapper costs 4x more at this size
        U, s, Vt, info = lapack.dgesdd(J, full_matrices=False)
        if info != 0:
            U, s, Vt = np.linalg.svd(J, full_matrices=False)
        smin = float(s[-1])
        singular = smin < cfg.sigma_min
        if singular:
            lam2 = (1.0 - (smin / cfg.sigma_min) ** 2) * cfg.damping_max**2
            inv_s = s / (s * s + lam2)
        else:
            inv_s = 1.0 / s
        J_pinv = (Vt.T * inv_s) @ U.T  # (n, m)
        qdd = J_pinv @ (a - terms.Jdot_v)
        if self.redundant:
            qdd0 = cfg.null_stiffness * self.robot.difference(q, self.posture)
            qdd0 -= cfg.null_damping * v
            qdd += (self._eye - J_pinv @ J) @ qdd0
        tau = terms.M @ qdd + J.T @ f_feedforward  # Eq. (9)
        tau += terms.bias
        saturated = False
        if cfg.torque_limit is not None:
            clipped = np.clip(tau, -cfg.torque_limit, cfg.torque_limit)
            saturated = bool(np.any(clipped != tau))
            tau = clipped
        flt.step(f_filter)
        return ControlOutput(tau, xi, dxi, smin, singular, saturated, error)
