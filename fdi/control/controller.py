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
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.frozen import record
from ..core.jit import kernel
from ..core.linalg import cho_solve, cholesky, log3, sym_eig_min
from ..model.rigid_body import Terms
from ..model.robot import Robot
from .impedance_filter import ImpedanceFilter
from .potentials import POTENTIALS, Potential, potential_gradient

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "ControllerConfig",
    "ControllerParams",
    "ControllerState",
    "controller_params",
    "controller_step",
    "new_controller_state",
]


@record
class ControllerConfig:
    """Impedance control, Eqs. (5)-(11).

    Md, Bd, Kd: target impedance [kg], [N s/m], [N/m], (m, m); Kp, Kv: PD gains on the
    impedance error [N/m], [N s/m], diagonal (m, m). potential: U_p of Eq. (10).
    sigma_min: smallest singular value of J under which damping starts and the singular
    flag is raised [m]; damping_max: the damping at sigma = 0 [m]. null_stiffness,
    null_damping: joint posture and damping gains of the null-space term [1/s^2], [1/s].
    torque_limit: |tau| bound, (n,) [N m], or None.
    """

    Md: np.ndarray  # (m, m)
    Bd: np.ndarray  # (m, m)
    Kd: np.ndarray  # (m, m)
    Kp: np.ndarray  # (m, m)
    Kv: np.ndarray  # (m, m)
    potential: Potential
    sigma_min: float
    damping_max: float
    null_stiffness: float
    null_damping: float
    torque_limit: np.ndarray | None  # (n,)

    @classmethod
    def parse(cls, sec: Section, robot: Robot) -> ControllerConfig:
        """The ``controller`` section for ``robot``'s n joints and m task axes."""
        n, m = robot.nv, robot.m
        imp = sec.section("impedance")
        sing = sec.section("singularity", required=False)
        null = sec.section("null_space", required=False)
        limit = sec.raw("torque_limit", None)
        potential = POTENTIALS.parse(
            sec.section("potential", required=False), robot.dims, "quadratic"
        )
        cfg = cls(
            Md=imp.matrix("inertia", m),
            Bd=imp.matrix("damping", m),
            Kd=imp.matrix("stiffness", m),
            Kp=sec.matrix("kp", m, diagonal=True),
            Kv=sec.matrix("kv", m, diagonal=True),
            potential=potential,
            sigma_min=sing.number("sigma_min", 0.02, positive=True),
            damping_max=sing.number("damping_max", 0.02, positive=True),
            null_stiffness=null.number("stiffness", 0.0, nonneg=True),
            null_damping=null.number("damping", 0.0, nonneg=True),
            torque_limit=None if limit is None else sec.vector("torque_limit", n, positive=True),
        )
        for s in (imp, sing, null, sec):
            s.done()
        return cfg


# entries of ControllerState.flags
SIGMA_MIN, SINGULAR, SATURATED = range(3)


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
