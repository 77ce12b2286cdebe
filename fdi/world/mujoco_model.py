"""The arm as MuJoCo's model: an MJCF written from the Pinocchio model of the URDF.

One body per joint, nested as Pinocchio's tree: the body's frame is the joint's frame
(``jointPlacements``), its inertial the link inertia Pinocchio holds for that joint (the
URDF's links merged over fixed joints, about the centre of mass, in the joint's frame), so
the two models are the same rigid-body system; ``model_agreement`` measures how closely.
What fdi's own plant models differently is MuJoCo's here (docs/model.md, "MuJoCo"):

- the URDF's damping as MuJoCo's joint ``damping``;
- the plant's Coulomb friction as the joint's ``frictionloss`` (MuJoCo's friction-loss
  constraint, one magnitude per joint: the mean of ``coulomb.positive`` and ``negative``);
- ``plant.armature`` (rotor inertia on the joint's diagonal, unknown to the observer);
- the URDF's position limits as MuJoCo's joint limits (its soft constraint, default solref
  and solimp) when ``plant.joint_limits`` is on;
- a massless body at the end-effector frame, welded to its link, carrying the site of a
  force and a torque sensor: MuJoCo's F/T sensor at the wrist, and the body the person's
  force is applied to.

There is no geometry, so nothing collides (a user's MJCF, ``fdi.world.mujoco_user``, may
have it).
``mujoco`` is imported only here and in ``fdi.world.mujoco_plant``: it is an optional
dependency (the ``mujoco`` extra).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError, ModelError
from ..model.robot import Robot

__all__ = [
    "SENSOR_BODY",
    "SENSOR_SITE",
    "JointMap",
    "ModelAgreement",
    "MujocoArm",
    "angle_box",
    "generated_arm",
    "import_mujoco",
    "joint_kind",
    "joint_map",
    "mjcf",
    "model_agreement",
    "quaternion",
    "to_mujoco",
    "to_pinocchio",
]

SENSOR_BODY, SENSOR_SITE = "fdi_sensor", "fdi_ft"
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ")
_CONTINUOUS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ")  # q: (cos, sin)


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a ConfigError saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ConfigError(
            "plant.engine: mujoco needs the mujoco package, which is not installed: "
            "pip install 'fdi-cobot[mujoco]'"
        ) from exc
    return mujoco


def joint_kind(robot: Robot, j: int) -> tuple[str, np.ndarray]:
    """MuJoCo's joint type and axis (3,) for Pinocchio's joint j."""
    joint = robot.model.joints[j]
    name = joint.shortname()
    if name in _REVOLUTE or name in _PRISMATIC or name in _CONTINUOUS:
        kind = "slide" if name in _PRISMATIC else "hinge"
        return kind, np.eye(3)["XYZ".index(name[-1])]
    if name in (
        "JointModelRevoluteUnaligned",
        "JointModelPrismaticUnaligned",
        "JointModelRevoluteUnboundedUnaligned",
    ):
        kind = "slide" if "Prismatic" in name else "hinge"
        return kind, np.asarray(joint.extract().axis, dtype=float)
    raise ModelError(
        f"plant.engine: mujoco: joint {robot.model.names[j]!r} of {robot.name} is a {name}; "
        "the MJCF fdi writes takes revolute (bounded or not) and prismatic joints only"
    )


class JointMap(NamedTuple):
    """Pinocchio's q and v against MuJoCo's qpos and qvel: joint i is q[iq[i]] (or, where
    ``unbounded``, its cos and sin at q[iq[i]], q[iq[i] + 1]) and qpos[iv[i]]; Pinocchio's
    v[k] is qvel[dof[k]] (and the torque tau[k] is qfrc_applied[dof[k]])."""

    iq: np.ndarray  # (n,) int64
    iv: np.ndarray  # (n,) int64
    dof: np.ndarray  # (n,) int64
    unbounded: np.ndarray  # (n,) bool
    same: bool  # q is qpos and v is qvel: the conversions are copies


def joint_map(
    robot: Robot,
    qposadr: np.ndarray | None = None,  # (n,) int: MuJoCo's qpos address of joint j
    dofadr: np.ndarray | None = None,  # (n,) int: MuJoCo's qvel address of joint j
) -> JointMap:
    """The map between Pinocchio's joints 1..n (in order) and MuJoCo's, given each joint's
    MuJoCo addresses; None for the MJCF fdi writes, whose bodies are in Pinocchio's joint
    order (the addresses are Pinocchio's v indices)."""
    joints = [robot.model.joints[j] for j in range(1, robot.model.njoints)]
    iq = np.array([J.idx_q for J in joints], dtype=np.int64)
    vidx = np.array([J.idx_v for J in joints], dtype=np.int64)
    unbounded = np.array([J.nq == 2 for J in joints], dtype=bool)
    iv = vidx if qposadr is None else np.asarray(qposadr, dtype=np.int64)
    dof = np.zeros(robot.nv, dtype=np.int64)
    dof[vidx] = vidx if dofadr is None else np.asarray(dofadr, dtype=np.int64)
    same = (
        not unbounded.any()
        and bool(np.array_equal(iv, iq))
        and bool(np.array_equal(dof, np.arange(robot.nv)))
    )
    return JointMap(iq, iv, dof, unbounded, same)


class MujocoArm(NamedTuple):
    """A compiled MuJoCo model of the true arm, as the plant runs it."""

    model: Any  # mujoco.MjModel
    joints: JointMap
    bodies: tuple[str, ...]  # (njoints - 1,): the body whose frame is Pinocchio's joint j
    locked: tuple[str, ...]  # the MJCF's joints welded (not in the joint map)


def generated_arm(robot: Robot, xml: str) -> MujocoArm:
    """The arm of an MJCF written by ``mjcf``."""
    model = import_mujoco().MjModel.from_xml_string(xml)
    bodies = tuple(f"j{j}" for j in range(1, robot.model.njoints))
    return MujocoArm(model, joint_map(robot), bodies, ())


def to_mujoco(J: JointMap, q: np.ndarray, qpos: np.ndarray) -> None:
    """qpos (n,) from Pinocchio's q (nq,)."""
    if J.same:
        qpos[:] = q
        return
    for iq, iv, unbounded in zip(J.iq, J.iv, J.unbounded, strict=True):
        qpos[iv] = np.arctan2(q[iq + 1], q[iq]) if unbounded else q[iq]


def to_pinocchio(J: JointMap, qpos: np.ndarray, q: np.ndarray) -> None:
    """q (nq,) from MuJoCo's qpos (n,)."""
    if J.same:  # once per MuJoCo step: the common case is a copy
        q[:] = qpos
        return
    for iq, iv, unbounded in zip(J.iq, J.iv, J.unbounded, strict=True):
        if unbounded:
            q[iq], q[iq + 1] = np.cos(qpos[iv]), np.sin(qpos[iv])
        else:
            q[iq] = qpos[iv]


def _vec(x: np.ndarray) -> str:
    return " ".join(f"{float(a):.17g}" for a in x)


def mjcf(
    robot: Robot,
    *,
    timestep: float,
    frictionloss: np.ndarray,  # (n,) [N m]
    armature: np.ndarray,  # (n,) [kg m^2]
    limits: bool,
    integrator: str = "RK4",
) -> str:
    """The MJCF of ``robot`` (the true arm: its masses as the plant has them), integrated by
    MuJoCo's ``integrator`` (RK4, or Euler: semi-implicit) at ``timestep`` [s]."""
    model = robot.model
    lo, hi = robot.limits
    ee = model.frames[robot.frame_id]
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int) -> str:
        X, inertia = model.jointPlacements[j], model.inertias[j]
        kind, axis = joint_kind(robot, j)
        joint = model.joints[j]
        iv, iq = model.joints[j].idx_v, model.joints[j].idx_q
        full = inertia.inertia  # about the centre of mass, in the joint's frame
        fi = _vec(full[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])  # xx yy zz xy xz yz
        bounded = limits and joint.nq == 1 and np.isfinite(lo[iq]) and np.isfinite(hi[iq])
        stop = f' limited="true" range="{lo[iq]:.17g} {hi[iq]:.17g}"' if bounded else ""
        # MuJoCo refuses a moving body without mass: a massless link gets a microgram
        mass = max(float(inertia.mass), 1e-9)
        inner = "".join(body(c) for c in children.get(j, []))
        if j == ee.parentJoint:
            P = ee.placement
            inner += (
                f'<body name="{SENSOR_BODY}" pos="{_vec(P.translation)}" '
                f'quat="{_vec(quaternion(P.rotation))}"><site name="{SENSOR_SITE}"/></body>'
            )
        return (
            f'<body name="j{j}" pos="{_vec(X.translation)}" '
            f'quat="{_vec(quaternion(X.rotation))}">'
            f'<joint name="q{j}" type="{kind}" axis="{_vec(axis)}"{stop} '
            f'damping="{robot.damping[iv]:.17g}" frictionloss="{frictionloss[iv]:.17g}" '
            f'armature="{armature[iv]:.17g}"/>'
            f'<inertial pos="{_vec(inertia.lever)}" mass="{mass:.17g}" fullinertia="{fi}"/>'
            f"{inner}</body>"
        )

    return (
        f'<mujoco model="{robot.name}"><compiler angle="radian"/>'
        f'<option timestep="{timestep:.17g}" gravity="{_vec(model.gravity.linear)}" '
        f'integrator="{integrator}"><flag contact="disable"/></option>'
        f"<worldbody>{''.join(body(c) for c in children.get(0, []))}</worldbody>"
        f'<sensor><force name="force" site="{SENSOR_SITE}"/>'
        f'<torque name="torque" site="{SENSOR_SITE}"/></sensor></mujoco>'
    )


def quaternion(R: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) (4,) of the rotation R (3, 3)."""
    q = pin.Quaternion(np.asarray(R))
    return np.array([q.w, q.x, q.y, q.z])


def angle_box(robot: Robot, J: JointMap) -> tuple[np.ndarray, np.ndarray]:
    """Where random test postures are drawn: each joint's angle (n,) within its limits, or
    in [-pi, pi] where it has none or is continuous."""
    lo, hi = robot.limits
    lo = np.where(np.isfinite(lo[J.iq]) & ~J.unbounded, lo[J.iq], -np.pi)
    hi = np.where(np.isfinite(hi[J.iq]) & ~J.unbounded, hi[J.iq], np.pi)
    return lo, hi


class ModelAgreement(NamedTuple):
    """The largest relative differences of MuJoCo's terms from Pinocchio's over the states
    tried: M, g and the Coriolis and centrifugal torque C(q, v) v."""

    mass: float
    gravity: float
    coriolis: float
    states: int


def model_agreement(
    robot: Robot, arm: MujocoArm | str, states: int = 10, seed: int = 0
) -> ModelAgreement:
    """MuJoCo's M(q), g(q) and C(q, v) v against Pinocchio's at ``states`` random states
    (q uniform within the limits, or [-pi, pi] where unbounded; v standard normal) of the
    arm ``arm`` (or an MJCF ``mjcf`` wrote) models (with no armature: MuJoCo adds it to M)."""
    mujoco = import_mujoco()
    if isinstance(arm, str):
        arm = generated_arm(robot, arm)
    mm, J = arm.model, arm.joints
    md = mujoco.MjData(mm)
    rng = np.random.default_rng(seed)
    lo, hi = angle_box(robot, J)
    M = np.zeros((mm.nv, mm.nv))
    worst = np.zeros(3)
    q = np.zeros(robot.nq)
    for _ in range(states):
        angles = rng.uniform(lo, hi)  # (n,) in Pinocchio's joint order
        md.qpos[J.iv] = angles
        to_pinocchio(J, md.qpos, q)
        v = rng.standard_normal(robot.nv)
        md.qvel[:] = 0.0
        mujoco.mj_forward(mm, md)
        mujoco.mj_fullM(mm, md, M)
        g = md.qfrc_bias[J.dof].copy()
        md.qvel[J.dof] = v
        mujoco.mj_forward(mm, md)
        cv = md.qfrc_bias[J.dof] - g
        M_pin, g_pin = robot.mass_matrix(q), robot.gravity(q)
        cv_pin = robot.coriolis_matrix(q, v) @ v
        Mv = M[np.ix_(J.dof, J.dof)]
        for i, (a, b) in enumerate(((Mv, M_pin), (g, g_pin), (cv, cv_pin))):
            worst[i] = max(worst[i], np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))
    return ModelAgreement(float(worst[0]), float(worst[1]), float(worst[2]), states)
