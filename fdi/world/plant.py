"""The true arm that the controller and observer do not know exactly.

It is the nominal URDF with, on top: Coulomb friction that opposes motion (the paper's
uncertainty, Section 5.1, with the physical sign), an optional uniform mass/inertia scaling
(a parameter error), the URDF's position limits as stiff stops (``fdi.world.joint_limits``)
and the interaction force. It is integrated with classical RK4
substeps inside each control period, the torque held (zero-order hold), configurations
advanced on the joint manifold so that continuous joints stay on it.

``plant_step`` is compiled over the rigid-body kernel; ``fdi.world.pinocchio_plant.Plant``
integrates the same equations over Pinocchio's ``aba``, the reference this one is tested
against. They share the friction, the stops and the interaction force kernels.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.bounds import check_mass_scale, check_substeps
from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.jit import as_array, kernel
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
from ..model.stiffness import Stiffness, stiffness
from .contact import ContactParams, contact_force, no_contact
from .interaction import interaction_force
from .joint_limits import JointStops, limit_torque, no_stops
from .names import PLANT_ENGINES

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "PLANT_ENGINES",
    "PlantConfig",
    "PlantParams",
    "PlantWork",
    "friction_torque",
    "plant_params",
    "plant_step",
    "plant_stiffness",
]


@record
class PlantConfig:
    """The true arm: the nominal model plus what the nominal model does not know.

    coulomb_positive, coulomb_negative: Coulomb friction magnitude for v > 0 and v < 0,
        (n,) [N m]; the torque opposes motion: -f_C tanh(v / coulomb_velocity).
    coulomb_velocity: regularisation speed of sign(v) [rad/s].
    mass_scale: every link's mass and inertia multiplied by this (parameter error).
    force_noise_std: white noise on the force sensor, (m,) [N].
    velocity_noise_std: white noise on the measured joint velocity, (n,) [rad/s].
    substeps: RK4 substeps per control period; 0 for 'auto' (from ``fdi.model.stiffness.stiffness``
        at the initial posture).
    joint_limits: the URDF's position limits act as stops (``fdi.world.joint_limits``);
        False lets the joints pass them, as before the stops existed.
    engine: who integrates the true arm: ``pinocchio`` (fdi's own plant) or ``mujoco``
        (``fdi.world.mujoco_plant``: MuJoCo's dynamics, friction loss, limits and F/T sensor).
    armature: rotor inertia added to each joint's diagonal of M, (n,) [kg m^2]; MuJoCo
        only (fdi's own plant has none); None is zero.
    """

    coulomb_positive: np.ndarray  # (n,)
    coulomb_negative: np.ndarray  # (n,)
    coulomb_velocity: float
    mass_scale: float
    force_noise_std: np.ndarray  # (m,)
    velocity_noise_std: np.ndarray  # (n,)
    substeps: int
    joint_limits: bool = True
    engine: str = "pinocchio"
    armature: np.ndarray | None = None  # (n,)

    @classmethod
    def parse(cls, sec: Section, n: int, m: int) -> PlantConfig:
        """The ``plant`` section for an arm of n joints and m task axes."""
        c = sec.section("coulomb", required=False)
        pos = c.vector("positive", n, 0.0, nonneg=True)
        neg = c.vector("negative", n, pos.tolist(), nonneg=True)
        velocity = c.number("velocity", 0.01, positive=True)
        scale = sec.number("mass_scale", 1.0, positive=True)
        check_mass_scale(scale)
        armature = sec.vector("armature", n, 0.0, nonneg=True)
        plant = cls(
            coulomb_positive=pos,
            coulomb_negative=neg,
            coulomb_velocity=velocity,
            mass_scale=scale,
            force_noise_std=sec.vector("force_noise_std", m, 0.0, nonneg=True),
            velocity_noise_std=sec.vector("velocity_noise_std", n, 0.0, nonneg=True),
            substeps=0
            if sec.raw("substeps", 1) == "auto"
            else sec.integer("substeps", 1, minimum=1),
            joint_limits=sec.boolean("joint_limits", True),
            engine=sec.choice("engine", PLANT_ENGINES, "pinocchio"),
            armature=armature,
        )
        check_substeps(plant.substeps, sec.key("substeps"))
        if plant.engine != "mujoco" and np.any(armature):
            raise ConfigError(
                f"{sec.key('armature')}: got {armature.tolist()}, expected zeros: "
                "fdi's own plant has no rotor inertia (it needs plant.engine: mujoco)"
            )
        c.done()
        sec.done()
        return plant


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
    MuJoCo the Coulomb friction is its friction-loss constraint, solved within the step,
    not the stiff tanh of fdi's plant: it sets no time scale."""
    coulomb = np.maximum(cfg.coulomb_positive, cfg.coulomb_negative)
    if cfg.engine == "mujoco":
        coulomb = np.zeros_like(coulomb)
    return stiffness(robot, coulomb, cfg.coulomb_velocity, q, dt)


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
    limit_torque(P.stops, q, v, W.total)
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
