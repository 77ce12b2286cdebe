"""The true arm that the controller and observer do not know exactly.

It is the nominal URDF with, on top: Coulomb friction that opposes motion (the paper's
uncertainty, Section 5.1, with the physical sign), an optional uniform mass/inertia scaling
(a parameter error), the URDF's position limits as stiff stops (``fdi.world.joint_limits``)
and the interaction force. It is integrated with classical RK4 (or, with
``plant.integrator: semi_implicit``, semi-implicit Euler: one evaluation a substep)
substeps inside each control period, the torque held (zero-order hold), configurations
advanced on the joint manifold so that continuous joints stay on it.

``plant_step`` is compiled over the rigid-body kernel; ``fdi.world.pinocchio_plant.Plant``
integrates the same equations over Pinocchio's ``aba``, the reference this one is tested
against. They share the friction, the stops and the interaction force kernels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.jit import as_array, kernel, subkernel
from ..model.rigid_body import (
    RigidBody,
    RigidBodyWork,
    Terms,
    forward_dynamics,
    integrate,
    kinematics,
    point_force_torque,
)
from ..model.robot import Robot
from ..model.stiffness import RK4_LIMIT, SEMI_IMPLICIT_LIMIT, Stiffness, stiffness
from .contact import ContactParams, contact_force, no_contact
from .interaction import interaction_force
from .joint_limits import JointStops, limit_torque, no_stops
from .plant_config import PlantConfig

__all__ = [
    "PlantParams",
    "PlantWork",
    "friction_torque",
    "plant_params",
    "plant_step",
    "plant_stiffness",
]


class PlantParams(NamedTuple):
    """Friction of the true arm: F v + (mean + half s) s, s = tanh(v / v_c), which tends to
    +f_pos for v >> v_c and -f_neg for v << -v_c (mean and half the difference of the
    two magnitudes), the RK4 substeps per period, and the joints' stops."""

    damping: np.ndarray  # (n,) viscous F [N m s/rad]
    mean: np.ndarray  # (n,) [N m]
    half: np.ndarray  # (n,) [N m]
    inv_vc: float  # 1 / v_c [s/rad]
    coulomb: bool
    substeps: int
    contact: ContactParams  # a person touching the arm away from the sensor (fdi.world.contact)
    stops: JointStops  # the position limits (fdi.world.joint_limits)
    semi_implicit: bool = False  # the integrator: semi-implicit Euler, else RK4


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


def plant_stiffness(robot: Robot, cfg: PlantConfig, q: np.ndarray, dt: float) -> Stiffness:
    """The stiffest joint of the true arm of ``cfg`` at q (``fdi.model.stiffness``). On
    MuJoCo the Coulomb friction is by default its friction-loss constraint, solved within
    the step, not the stiff tanh of fdi's plant: it sets no time scale."""
    coulomb = np.maximum(cfg.coulomb_positive, cfg.coulomb_negative)
    if cfg.engine == "mujoco" and cfg.coulomb_law == "frictionloss":
        coulomb = np.zeros_like(coulomb)
    limit = SEMI_IMPLICIT_LIMIT if cfg.integrator == "semi_implicit" else RK4_LIMIT
    return stiffness(robot, coulomb, cfg.coulomb_velocity, q, dt, limit)


def plant_params(
    cfg: PlantConfig,
    damping: np.ndarray,
    ideal: bool = False,
    substeps: int | None = None,
    contact: ContactParams | None = None,
    stops: JointStops | None = None,
) -> PlantParams:
    """ideal drops the Coulomb friction (the mass error is dropped by the caller's model);
    substeps: the RK4 substeps when the config says ``auto``; contact: its kernels' view
    (``fdi.world.contact.contact_params``), none by default; stops: the joints' limits
    (``fdi.world.joint_limits.joint_stops``), none by default."""
    n = len(damping)
    fpos = np.zeros(n) if ideal else np.array(cfg.coulomb_positive, dtype=float)
    fneg = np.zeros(n) if ideal else np.array(cfg.coulomb_negative, dtype=float)
    sub = cfg.substeps if cfg.substeps > 0 else substeps
    if sub is None or sub < 1:
        raise ValueError("plant_params: substeps 'auto' needs the substeps from plant_stiffness()")
    return PlantParams(
        as_array(damping),
        0.5 * (fpos + fneg),
        0.5 * (fpos - fneg),
        1.0 / float(cfg.coulomb_velocity),
        bool(fpos.any() or fneg.any()),
        int(sub),
        contact if contact is not None else no_contact(),
        stops if stops is not None else no_stops(n),
        cfg.integrator == "semi_implicit",
    )


def new_plant_work(nq: int, n: int, m: int) -> PlantWork:
    z = np.zeros
    return PlantWork(
        q2=z(nq),
        q3=z(nq),
        q4=z(nq),
        v2=z(n),
        v3=z(n),
        v4=z(n),
        a1=z(n),
        a2=z(n),
        a3=z(n),
        a4=z(n),
        total=z(n),
        fric=z(n),
        f=z(m),
        dp=z(m),
        fc=z(3),
        scratch=z(3),
    )


@kernel
def friction_torque(P: PlantParams, v: np.ndarray, out: np.ndarray) -> None:
    """out (n,) = F v + tau_c(v), the friction torque on the left of Eq. (1) [N m]."""
    for i in range(v.shape[0]):
        c = 0.0
        if P.coulomb:
            s = math.tanh(v[i] * P.inv_vc)
            c = (P.mean[i] + P.half[i] * s) * s
        out[i] = c + P.damping[i] * v[i]


@subkernel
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
    limit_torque(P.stops, q, v, W.total)
    if contact_force(P.contact, t, W.scratch, W.fc):
        point_force_torque(rb, w, P.contact.joint, P.contact.point, W.fc, W.total)
    return forward_dynamics(rb, w, v, W.total, T, out)


@subkernel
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
    """Advance (q, v) in place from t over one control period dt [s] with tau held (RK4,
    or semi-implicit Euler when ``P.semi_implicit``).

    False if the mass matrix stopped being positive definite (a non-finite state)."""
    n = v.shape[0]
    h = dt / P.substeps
    h2, h6 = 0.5 * h, h / 6.0
    ok = True
    for sub in range(P.substeps):
        ti = t + sub * h
        ok &= _acceleration(rb, w, T, P, W, force_code, force_p, force_state, ti, q, v, tau, W.a1)
        if P.semi_implicit:  # v first, then q moved by the new v
            for j in range(n):
                v[j] = v[j] + h * W.a1[j]
            integrate(rb, q, v, h, q)
            continue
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
