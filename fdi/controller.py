"""Task-space impedance control, Section 3 (Eqs. 5-11), for any n >= m.

The torque is the inverse-dynamics law of Eq. (9),

    tau = M qdd* + C v + g + F v + J^T f_ff,   J qdd* = a - Jdot v,

with the complementary action of Eq. (10),

    a = ddp_d - ddp_f + Md^-1 [grad U(xi) + Kv dxi],   xi = p_d - p - p_f.

``J qdd* = a - Jdot v`` is solved with J^+ = J^T (J J^T + lambda^2 I)^-1: the exact inverse
(n == m) or pseudo-inverse (n > m) while the smallest singular value of J stays above
``sigma_min`` (lambda = 0), damped least squares below it, with the ``singular`` flag
raised. For n > m a joint posture and damping acceleration is added in the null space of
J, so it does not disturb the task. ``controller_step`` is the one implementation; the
``ImpedanceController`` class and both simulation engines call it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from ._jit import as_array, kernel
from .linalg import cho_solve, cholesky, log3, sym_eig_min
from .potentials import potential_gradient
from .records import ControllerConfig
from .rigid_body import Terms
from .robot import Robot
from .trajectory import Reference

__all__ = [
    "ControlOutput",
    "ControllerParams",
    "ControllerState",
    "ImpedanceController",
    "ImpedanceFilter",
    "controller_params",
    "controller_step",
    "new_controller_state",
]

# entries of ControllerState.flags
SIGMA_MIN, SINGULAR, SATURATED = range(3)


class ImpedanceFilter:
    """p_f = [Md s^2 + Bd s + Kd]^-1 f, kept as its own state z = (p_f, dp_f).

    The state is advanced by the exact zero-order-hold discretisation of the linear filter,
    so dp_f and ddp_f come from the state, never from differentiating a signal.
    """

    def __init__(self, Md: np.ndarray, Bd: np.ndarray, Kd: np.ndarray, dt: float) -> None:
        m = Md.shape[0]
        self.m = m
        self.dt = dt  # period [s]
        self.Md_inv = np.linalg.inv(Md)
        A = np.zeros((2 * m, 2 * m))  # continuous state matrix of (p_f, dp_f)
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -self.Md_inv @ np.asarray(Kd, float)
        A[m:, m:] = -self.Md_inv @ np.asarray(Bd, float)
        self.A_acc = A[m:, :].copy()  # (m, 2m): ddp_f = A_acc z + Md^-1 f
        block = np.zeros((3 * m, 3 * m))
        block[: 2 * m, : 2 * m] = A
        block[m : 2 * m, 2 * m :] = self.Md_inv
        e = expm(block * dt)
        self.Ad = e[: 2 * m, : 2 * m].copy()  # (2m, 2m)
        self.Bz = e[: 2 * m, 2 * m :].copy()  # (2m, m)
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
        return self.A_acc @ self.z + self.Md_inv @ f

    def step(self, f: np.ndarray) -> None:
        """Advance one period with f held (a new array: earlier views stay valid)."""
        self.z = self.Ad @ self.z + self.Bz @ f


class ControllerParams(NamedTuple):
    """Everything fixed about the controller, as the kernel reads it."""

    Md_inv: np.ndarray  # (m, m)
    MdKv: np.ndarray  # (m, m) Md^-1 Kv
    pot_code: int  # the potential U_p: kind and parameters
    pot_p: np.ndarray
    Ad: np.ndarray  # (2m, 2m) impedance filter, exact zero-order hold
    Bz: np.ndarray  # (2m, m)
    A_acc: np.ndarray  # (m, 2m)
    sigma_min: float  # [m]
    damping_max: float  # [m]
    null_stiffness: float  # [1/s^2]
    null_damping: float  # [1/s]
    torque_limit: np.ndarray  # (n,) [N m]; inf where unlimited
    redundant: bool  # n > m
    rot_idx: np.ndarray  # (k,) int64: task indices of rotation entries
    rot_axis: np.ndarray  # (k,) int64: their world axes


class ControllerState(NamedTuple):
    """The impedance filter's state, this step's outputs, and scratch."""

    z: np.ndarray  # (2m,) (p_f, dp_f)
    tau: np.ndarray  # (n,) outputs of the last step from here
    xi: np.ndarray  # (m,)
    dxi: np.ndarray  # (m,)
    error: np.ndarray  # (m,)
    flags: np.ndarray  # (3,) SIGMA_MIN, SINGULAR, SATURATED
    a: np.ndarray  # (m,) scratch from here on
    grad: np.ndarray  # (m,)
    B: np.ndarray  # (m, m)
    L: np.ndarray  # (m, m)
    eig_work: np.ndarray  # (m, m)
    y: np.ndarray  # (m,)
    Jpinv: np.ndarray  # (n, m)
    qdd: np.ndarray  # (n,)
    qdd0: np.ndarray  # (n,)
    Rerr: np.ndarray  # (3, 3)
    rv: np.ndarray  # (3,)
    z_next: np.ndarray  # (2m,)


def controller_params(
    cfg: ControllerConfig, dt: float, n: int, m: int, rotations: np.ndarray
) -> ControllerParams:
    """The kernel's view of a controller config; rotations (k, 2): (task index, world axis)."""
    flt = ImpedanceFilter(cfg.Md, cfg.Bd, cfg.Kd, dt)
    limit = np.full(n, np.inf) if cfg.torque_limit is None else np.array(cfg.torque_limit, float)
    rot = np.asarray(rotations, dtype=np.int64).reshape(-1, 2)
    return ControllerParams(
        Md_inv=flt.Md_inv.copy(),
        MdKv=flt.Md_inv @ np.asarray(cfg.Kv, dtype=float),
        pot_code=int(cfg.potential.code),
        pot_p=np.array(cfg.potential.params(cfg.Kp), dtype=float),
        Ad=flt.Ad,
        Bz=flt.Bz,
        A_acc=flt.A_acc,
        sigma_min=float(cfg.sigma_min),
        damping_max=float(cfg.damping_max),
        null_stiffness=float(cfg.null_stiffness),
        null_damping=float(cfg.null_damping),
        torque_limit=limit,
        redundant=n > m,
        rot_idx=np.ascontiguousarray(rot[:, 0]),
        rot_axis=np.ascontiguousarray(rot[:, 1]),
    )


def new_controller_state(n: int, m: int) -> ControllerState:
    z = np.zeros
    return ControllerState(
        z=z(2 * m),
        tau=z(n),
        xi=z(m),
        dxi=z(m),
        error=z(m),
        flags=z(3),
        a=z(m),
        grad=z(m),
        B=z((m, m)),
        L=z((m, m)),
        eig_work=z((m, m)),
        y=z(m),
        Jpinv=z((n, m)),
        qdd=z(n),
        qdd0=z(n),
        Rerr=z((3, 3)),
        rv=z(3),
        z_next=z(2 * m),
    )


@kernel
def controller_step(
    P: ControllerParams,
    S: ControllerState,
    T: Terms,
    pd: np.ndarray,
    dpd: np.ndarray,
    ddpd: np.ndarray,
    Rd: np.ndarray,
    v: np.ndarray,
    dq_posture: np.ndarray,
    f_filter: np.ndarray,
    f_ff: np.ndarray,
) -> None:
    """The torque for this period into S.tau, then advance the impedance filter.

    T: model terms at the measured state; pd, dpd, ddpd (m,), Rd (3, 3): the reference;
    v (n,): measured velocity; dq_posture (n,): the tangent from q to the null-space posture;
    f_filter (m,) [N]: the force driving the impedance filter; f_ff (m,) [N]: the force in
    the J^T f term of Eq. (9). Both are the measured force, less the fault estimate when
    accommodation is on.
    """
    n = v.shape[0]
    m = pd.shape[0]
    J, z = T.J, S.z
    # task error: p_d - p, and log3(R_d R^T) on rotation entries (orientation on SO(3))
    for i in range(m):
        S.error[i] = pd[i] - T.p[i]
    if P.rot_idx.shape[0] > 0:
        for r in range(3):
            for c in range(3):
                S.Rerr[r, c] = Rd[r, 0] * T.R[c, 0] + Rd[r, 1] * T.R[c, 1] + Rd[r, 2] * T.R[c, 2]
        log3(S.Rerr, S.rv)
        for k in range(P.rot_idx.shape[0]):
            S.error[P.rot_idx[k]] = S.rv[P.rot_axis[k]]
    for i in range(m):
        S.xi[i] = S.error[i] - z[i]  # Eq. (6)
        s = dpd[i] - z[m + i]
        for j in range(n):
            s -= J[i, j] * v[j]
        S.dxi[i] = s  # Eq. (7)
    # Eq. (10): a = ddp_d - ddp_f + Md^-1 [grad U(xi) + Kv dxi]
    potential_gradient(P.pot_code, P.pot_p, S.xi, S.grad)
    for i in range(m):
        s = ddpd[i]
        for j in range(2 * m):
            s -= P.A_acc[i, j] * z[j]
        for j in range(m):
            s += (
                -P.Md_inv[i, j] * f_filter[j] + P.Md_inv[i, j] * S.grad[j] + P.MdKv[i, j] * S.dxi[j]
            )
        S.a[i] = s
    # J^+ = J^T (J J^T + lambda^2 I)^-1, lambda from the smallest singular value of J
    for a in range(m):
        for b in range(m):
            s = 0.0
            for j in range(n):
                s += J[a, j] * J[b, j]
            S.B[a, b] = s
    smin = math.sqrt(max(sym_eig_min(S.B, S.eig_work), 0.0))
    singular = smin < P.sigma_min
    if singular:
        lam2 = (1.0 - (smin / P.sigma_min) ** 2) * P.damping_max**2
        for a in range(m):
            S.B[a, a] += lam2
    if not cholesky(S.B, S.L):
        for i in range(n):
            S.tau[i] = math.nan  # J J^T + lambda^2 I is PD unless J is not finite
        return
    for j in range(n):
        for a in range(m):
            S.y[a] = J[a, j]
        cho_solve(S.L, S.y, S.y)
        for a in range(m):
            S.Jpinv[j, a] = S.y[a]
    for i in range(m):
        S.a[i] -= T.Jdot_v[i]
    for j in range(n):
        s = 0.0
        for a in range(m):
            s += S.Jpinv[j, a] * S.a[a]
        S.qdd[j] = s
    if P.redundant:
        for j in range(n):
            S.qdd0[j] = P.null_stiffness * dq_posture[j] - P.null_damping * v[j]
        # qdd += (I - J^+ J) qdd0
        for a in range(m):
            s = 0.0
            for j in range(n):
                s += J[a, j] * S.qdd0[j]
            S.y[a] = s
        for j in range(n):
            s = S.qdd0[j]
            for a in range(m):
                s -= S.Jpinv[j, a] * S.y[a]
            S.qdd[j] += s
    saturated = False
    for i in range(n):
        s = T.bias[i]
        for j in range(n):
            s += T.M[i, j] * S.qdd[j]
        for a in range(m):
            s += J[a, i] * f_ff[a]  # Eq. (9)
        lim = P.torque_limit[i]
        if s > lim or s < -lim:
            s = min(max(s, -lim), lim)
            saturated = True
        S.tau[i] = s
    # advance the impedance filter with f_filter held over the period
    for i in range(2 * m):
        s = 0.0
        for j in range(2 * m):
            s += P.Ad[i, j] * z[j]
        for j in range(m):
            s += P.Bz[i, j] * f_filter[j]
        S.z_next[i] = s
    for i in range(2 * m):
        z[i] = S.z_next[i]
    S.flags[SIGMA_MIN] = smin
    S.flags[SINGULAR] = 1.0 if singular else 0.0
    S.flags[SATURATED] = 1.0 if saturated else 0.0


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
    """Eqs. (9)-(11) with an impedance filter, for a Robot with n >= m: the streaming
    interface a control loop calls once per period.

    posture: the null-space target configuration (nq,), used only when n > m.
    """

    def __init__(self, robot: Robot, cfg: ControllerConfig, dt: float, posture: np.ndarray) -> None:
        self.robot = robot
        self.cfg = cfg
        self.dt = dt
        self.params = controller_params(cfg, dt, robot.nv, robot.m, robot.rotations)
        self.state = new_controller_state(robot.nv, robot.m)
        self.posture = np.array(posture, dtype=float)
        self._R_eye = np.eye(3)

    @property
    def filter_state(self) -> np.ndarray:
        """(p_f, dp_f) of the impedance filter, (2m,)."""
        return self.state.z

    def reset(self) -> None:
        self.state.z[:] = 0.0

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

        terms: ``robot.terms(q, v)``; ref: the reference at this instant; f_filter,
        f_feedforward (m,) [N]: see ``controller_step``.
        """
        dq_post = self.robot.difference(q, self.posture)
        Rd = self._R_eye if ref.R is None else np.ascontiguousarray(ref.R, dtype=float)
        S = self.state
        controller_step(
            self.params,
            S,
            terms,
            as_array(ref.p),
            as_array(ref.dp),
            as_array(ref.ddp),
            Rd,
            as_array(v),
            as_array(dq_post),
            as_array(f_filter),
            as_array(f_feedforward),
        )
        return ControlOutput(
            S.tau.copy(),
            S.xi.copy(),
            S.dxi.copy(),
            float(S.flags[SIGMA_MIN]),
            bool(S.flags[SINGULAR]),
            bool(S.flags[SATURATED]),
            S.error.copy(),
        )
