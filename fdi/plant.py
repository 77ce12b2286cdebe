"""The true arm that the controller and observer do not know exactly.

It is the nominal URDF with, on top: Coulomb friction that opposes motion (the paper's
uncertainty, Section 5.1, with the physical sign), an optional uniform mass/inertia scaling
(a parameter error), and the interaction force. It is integrated with classical RK4
substeps inside each control period, the torque held (zero-order hold), configurations
advanced on the joint manifold so that continuous joints stay on it.

Two integrators of the same equations sit here side by side: ``plant_step``, compiled over
the rigid-body kernel, and ``Plant``, over Pinocchio's ``aba``: the reference the compiled
one is tested against. They share the friction and the interaction force kernels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ._jit import as_array, kernel
from .contact import ContactParams, contact_force, no_contact
from .interaction import interaction_force
from .records import PlantConfig
from .rigid_body import (
    RigidBody,
    RigidBodyWork,
    Terms,
    forward_dynamics,
    integrate,
    kinematics,
    point_force_torque,
)
from .robot import Robot

__all__ = [
    "RK4_LIMIT",
    "Plant",
    "PlantParams",
    "PlantWork",
    "Stiffness",
    "friction_torque",
    "plant_params",
    "plant_step",
    "stiffness",
]

# classical RK4 is stable for h lambda < 2.785 on a real negative eigenvalue -lambda
RK4_LIMIT = 2.785


class PlantParams(NamedTuple):
    """Friction of the true arm: F v + (mean + half s) s, s = tanh(v / v_c), which tends to
    +f_pos for v >> v_c and -f_neg for v << -v_c (mean and half the difference of the
    two magnitudes), and the RK4 substeps per period."""

    damping: np.ndarray  # (n,) viscous F [N m s/rad]
    mean: np.ndarray  # (n,) [N m]
    half: np.ndarray  # (n,) [N m]
    inv_vc: float  # 1 / v_c [s/rad]
    coulomb: bool
    substeps: int
    contact: ContactParams  # a person touching the arm away from the sensor (fdi.contact)


class PlantWork(NamedTuple):
    """RK4 stage buffers."""

    q2: np.ndarray  # (nq,)
    q3: np.ndarray
    q4: np.ndarray
    v2: np.ndarray  # (n,)
    v3: np.ndarray
    v4: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    a4: np.ndarray
    total: np.ndarray  # (n,)
    fric: np.ndarray  # (n,)
    f: np.ndarray  # (m,)
    dp: np.ndarray  # (m,)
    fc: np.ndarray  # (3,) the contact's force
    scratch: np.ndarray  # (3,)


class Stiffness(NamedTuple):
    """The plant's fastest time scale at one posture, and the RK4 substeps it needs."""

    rate: float  # lambda of the stiffest joint [1/s]
    joint: str  # its name
    substeps: int  # substeps per period that keep h lambda under RK4_LIMIT (with 20 % margin)


def stiffness(robot: Robot, cfg: PlantConfig, q: np.ndarray, dt: float) -> Stiffness:
    """The stiffest joint of the true arm at q: friction linearised about v = 0 acts like a
    damping F_i + f_C,i / v_c on joint i, whose rate is that damping times (M^-1)_ii. RK4 at
    step h is stable for h lambda < 2.785; beyond, the simulated friction chatters and
    results depend on the step (docs/arms.md, "Time scale of the plant")."""
    M = robot.mass_matrix(q)
    minv = np.diag(np.linalg.inv(0.5 * (M + M.T)))
    coulomb = np.maximum(cfg.coulomb_positive, cfg.coulomb_negative) / cfg.coulomb_velocity
    rates = minv * (coulomb + robot.damping)
    i = int(np.argmax(rates))
    need = max(1, int(np.ceil(1.2 * rates[i] * dt / RK4_LIMIT)))
    joint = next(
        robot.model.names[j]
        for j in range(1, robot.model.njoints)
        if robot.model.joints[j].idx_v <= i < robot.model.joints[j].idx_v + robot.model.joints[j].nv
    )
    return Stiffness(float(rates[i]), joint, need)


def plant_params(
    cfg: PlantConfig,
    damping: np.ndarray,
    ideal: bool = False,
    substeps: int | None = None,
    contact: ContactParams | None = None,
) -> PlantParams:
    """ideal drops the Coulomb friction (the mass error is dropped by the caller's model);
    substeps: the RK4 substeps when the config says ``auto``; contact: its kernels' view
    (``fdi.contact.contact_params``), none by default."""
    n = len(damping)
    fpos = np.zeros(n) if ideal else np.array(cfg.coulomb_positive, dtype=float)
    fneg = np.zeros(n) if ideal else np.array(cfg.coulomb_negative, dtype=float)
    sub = cfg.substeps if cfg.substeps > 0 else substeps
    if sub is None or sub < 1:
        raise ValueError("plant_params: substeps 'auto' needs the substeps from stiffness()")
    return PlantParams(
        as_array(damping),
        0.5 * (fpos + fneg),
        0.5 * (fpos - fneg),
        1.0 / float(cfg.coulomb_velocity),
        bool(fpos.any() or fneg.any()),
        int(sub),
        contact if contact is not None else no_contact(),
    )


def new_plant_work(nq: int, n: int, m: int) -> PlantWork:
    z = np.zeros
    return PlantWork(z(nq), z(nq), z(nq), *(z(n) for _ in range(9)), z(m), z(m), z(3), z(3))


@kernel
def friction_torque(P: PlantParams, v: np.ndarray, out: np.ndarray) -> None:
    """out (n,) = F v + tau_c(v), the friction torque on the left of Eq. (1) [N m]."""
    for i in range(v.shape[0]):
        c = 0.0
        if P.coulomb:
            s = math.tanh(v[i] * P.inv_vc)
            c = (P.mean[i] + P.half[i] * s) * s
        out[i] = c + P.damping[i] * v[i]


@kernel
def _acceleration(
    rb: RigidBody,
    w: RigidBodyWork,
    T: Terms,
    P: PlantParams,
    W: PlantWork,
    force_code: int,
    force_p: np.ndarray,
    force_state: bool,
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    out: np.ndarray,
) -> bool:
    """out = the joint acceleration (n,) at (t, q, v) under tau and the interaction force."""
    n, m = v.shape[0], W.f.shape[0]
    kinematics(rb, w, q, T)
    if force_state:
        for i in range(m):
            s = 0.0
            for j in range(n):
                s += T.J[i, j] * v[j]
            W.dp[i] = s
    interaction_force(force_code, force_p, t, T.p, W.dp, W.f)
    friction_torque(P, v, W.fric)
    for j in range(n):
        s = tau[j]
        for i in range(m):
            s -= T.J[i, j] * W.f[i]
        W.total[j] = s - W.fric[j]
    if contact_force(P.contact, t, W.scratch, W.fc):
        point_force_torque(rb, w, P.contact.joint, P.contact.point, W.fc, W.total)
    return forward_dynamics(rb, w, v, W.total, T, out)


@kernel
def plant_step(
    rb: RigidBody,
    w: RigidBodyWork,
    T: Terms,
    P: PlantParams,
    W: PlantWork,
    force_code: int,
    force_p: np.ndarray,
    force_state: bool,
    t: float,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    dt: float,
) -> bool:
    """Advance (q, v) in place from t over one control period dt [s] with tau held (RK4).

    False if the mass matrix stopped being positive definite (a non-finite state)."""
    n = v.shape[0]
    h = dt / P.substeps
    h2, h6 = 0.5 * h, h / 6.0
    ok = True
    for sub in range(P.substeps):
        ti = t + sub * h
        ok &= _acceleration(rb, w, T, P, W, force_code, force_p, force_state, ti, q, v, tau, W.a1)
        for j in range(n):
            W.v2[j] = v[j] + h2 * W.a1[j]
        integrate(rb, q, v, h2, W.q2)
        ok &= _acceleration(
            rb, w, T, P, W, force_code, force_p, force_state, ti + h2, W.q2, W.v2, tau, W.a2
        )
        for j in range(n):
            W.v3[j] = v[j] + h2 * W.a2[j]
        integrate(rb, q, W.v2, h2, W.q3)
        ok &= _acceleration(
            rb, w, T, P, W, force_code, force_p, force_state, ti + h2, W.q3, W.v3, tau, W.a3
        )
        for j in range(n):
            W.v4[j] = v[j] + h * W.a3[j]
        integrate(rb, q, W.v3, h, W.q4)
        ok &= _acceleration(
            rb, w, T, P, W, force_code, force_p, force_state, ti + h, W.q4, W.v4, tau, W.a4
        )
        # the RK4 combination, in the order of the reference plant
        for j in range(n):
            W.v2[j] = ((W.v2[j] + W.v3[j]) * 2.0 + v[j]) + W.v4[j]
            W.a2[j] = ((W.a2[j] + W.a3[j]) * 2.0 + W.a1[j]) + W.a4[j]
        integrate(rb, q, W.v2, h6, q)
        for j in range(n):
            v[j] = v[j] + h6 * W.a2[j]
    return ok


def declared_stiffness(robot: Robot, share: float, q: np.ndarray, dt: float) -> Stiffness:
    """``stiffness`` under a declared Coulomb friction of ``share`` of each joint's effort
    limit, regularised over 0.01 rad/s (what fdi-robots and fdi-init declare)."""
    fc = share * robot.effort_limits
    cfg = PlantConfig(
        coulomb_positive=fc,
        coulomb_negative=fc,
        coulomb_velocity=0.01,
        mass_scale=1.0,
        force_noise_std=np.zeros(1),
        velocity_noise_std=np.zeros(robot.nv),
        substeps=0,
    )
    return stiffness(robot, cfg, q, dt)


class Plant:
    """The reference integrator: M q'' + C v + g + F v + tau_c(v) = tau - J^T f_ext through
    Pinocchio's ``aba``, with the friction and interaction force of the compiled plant."""

    def __init__(self, robot: Robot, params: PlantParams) -> None:
        self.robot = robot  # the true arm (mass scale applied)
        self.params = params
        self._fric = np.zeros(robot.nv)
        self._f = np.zeros(robot.m)
        self._dp = np.zeros(robot.m)
        self._fc = np.zeros(3)
        self._scratch = np.zeros(3)

    def friction(self, v: np.ndarray) -> np.ndarray:
        """F v + tau_c(v) (n,) [N m]; it opposes v and enters on the left of Eq. (1)."""
        out = np.zeros(len(v))
        friction_torque(self.params, as_array(v), out)
        return out

    def acceleration(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, force: tuple
    ) -> np.ndarray:
        """Joint acceleration (n,) at (t, q, v) under tau and the interaction force
        ``force`` = (kind code, parameters, state dependent)."""
        r = self.robot
        code, params, state = force
        J = pin.computeFrameJacobian(r.model, r.data, q, r.frame_id, pin.LOCAL_WORLD_ALIGNED)
        J = J[list(r.rows), :]
        placement = r.data.oMf[r.frame_id] if state else None
        p = r._coordinates(placement) if placement is not None else self._dp
        dp = J @ v if state else self._dp
        interaction_force(code, params, t, as_array(p), as_array(dp), self._f)
        friction_torque(self.params, as_array(v), self._fric)
        total = tau - J.T @ self._f
        total -= self._fric
        if contact_force(self.params.contact, t, self._scratch, self._fc):
            total += self.contact_torque(q, self._fc)
        return pin.aba(r.model, r.data, q, v, total).copy()

    def contact_torque(self, q: np.ndarray, force: np.ndarray) -> np.ndarray:
        """J_c^T force (n,) [N m] from Pinocchio's joint Jacobian, moved to the contact point
        (the reference for ``rigid_body.point_force_torque``)."""
        r, C = self.robot, self.params.contact
        pin.computeJointJacobians(r.model, r.data, q)
        Jj = pin.getJointJacobian(r.model, r.data, C.joint, pin.LOCAL_WORLD_ALIGNED)
        oMi = r.data.oMi[C.joint]
        arm = oMi.rotation @ C.point  # from the joint's origin to the point, world frame
        Jc = Jj[:3] - pin.skew(arm) @ Jj[3:]  # v_c = v_o + omega x arm
        return Jc.T @ force

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, force: tuple
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) after one control period dt [s] from t with tau held (RK4)."""
        r = self.robot
        h = dt / self.params.substeps
        h2, h6 = 0.5 * h, h / 6.0
        acc = self.acceleration
        for i in range(self.params.substeps):
            ti = t + i * h
            a1 = acc(ti, q, v, tau, force)
            v2 = v + h2 * a1
            a2 = acc(ti + h2, r.integrate(q, v, h2), v2, tau, force)
            v3 = v + h2 * a2
            a3 = acc(ti + h2, r.integrate(q, v2, h2), v3, tau, force)
            v4 = v + h * a3
            a4 = acc(ti + h, r.integrate(q, v3, h), v4, tau, force)
            q = r.integrate(q, ((v2 + v3) * 2.0 + v) + v4, h6)
            v = v + h6 * (((a2 + a3) * 2.0 + a1) + a4)
        return q, v
