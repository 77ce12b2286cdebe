"""A user's MJCF as the plant (``plant.mjcf``): an arm model fdi did not write, for example
MuJoCo Menagerie's, with its own inertials, damping, friction loss, armature and limits.

It is read with MuJoCo's ``MjSpec`` and changed only where fdi's run needs it
(docs/model.md, "A user's MJCF"):

- each URDF joint is the MJCF joint ``plant.joint_map`` names (by default, the one of the
  same name); MJCF joints left out, a gripper's fingers say, are welded to their bodies;
- actuators, tendons, equality constraints and keyframes are removed, and bodies'
  ``gravcomp`` zeroed: fdi's controller is the only source of torque, and the arm is the
  URDF's serial chain;
- the timestep and the integrator are the plant's (its gravity must be ``robot.gravity``);
  contacts act only with ``plant.collisions: true``; ``plant.joint_limits: false`` turns
  the MJCF's limits off;
- under the body of each mapped joint a massless body is added at that joint's frame in
  Pinocchio's model (where the forces are applied and the poses read), and under the
  wrist's one the massless sensor body with its F/T site, as in fdi's own MJCF.

The MJCF must move as the URDF does: the frames are matched at one random posture and
checked at two more, to 0.1 mm and 1e-4 rad, relative to the arm's base, which may sit
anywhere in MuJoCo's world, unturned.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..model.robot import Robot
from .mujoco_config import MujocoModelConfig
from .mujoco_model import (
    SENSOR_BODY,
    SENSOR_SITE,
    JointMap,
    MujocoArm,
    angle_box,
    import_mujoco,
    joint_kind,
    joint_map,
    quaternion,
    to_pinocchio,
)

__all__ = ["FRAME_TOLERANCE", "user_arm"]

FRAME_TOLERANCE = 1e-4  # [m] and [rad]: how far the MJCF's frames may be from the URDF's


def user_arm(
    robot: Robot,
    cfg: MujocoModelConfig,
    *,
    timestep: float,
    integrator: str,
    limits: bool,
) -> MujocoArm:
    """The MuJoCo model of ``cfg.mjcf``, prepared as this module's docstring says, stepped by
    MuJoCo's ``integrator`` (``RK4`` or ``Euler``) at ``timestep`` [s]."""
    mj = import_mujoco()
    path = cfg.mjcf
    if path is None:
        raise ValueError("user_arm needs plant.mjcf")
    try:
        spec = mj.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo's parser says what is wrong, in one line
        raise ConfigError(f"plant.mjcf: MuJoCo could not read {str(path)!r}: {exc}") from exc
    model = robot.model
    urdf = [model.names[j] for j in range(1, model.njoints)]
    joints = {j.name: j for j in spec.joints}
    pairs = dict(cfg.joint_map) if cfg.joint_map else {u: u for u in urdf if u in joints}
    theirs = ", ".join(joints) or "none"
    for name, u in pairs.items():
        if name not in joints:
            raise ConfigError(
                f"plant.joint_map: {name!r} is not a joint of {path.name} (its joints: {theirs})"
            )
        if u not in urdf:
            raise ConfigError(
                f"plant.joint_map: {u!r} is not a joint of {robot.name}'s URDF (its joints: "
                f"{', '.join(urdf)})"
            )
    missing = [u for u in urdf if u not in pairs.values()]
    if missing:
        raise ConfigError(
            f"plant.joint_map: the URDF's joints {', '.join(missing)} have no joint in "
            f"{path.name} (its joints: {theirs}); map each, MJCF name: URDF name"
        )
    kinds = {"hinge": mj.mjtJoint.mjJNT_HINGE, "slide": mj.mjtJoint.mjJNT_SLIDE}
    for name, u in pairs.items():
        want = joint_kind(robot, urdf.index(u) + 1)[0]
        if joints[name].type != kinds[want]:
            got = str(joints[name].type).rsplit("_", 1)[-1].lower()
            raise ConfigError(
                f"plant.joint_map: MJCF joint {name!r} is a {got} joint, URDF joint {u!r} a {want}"
            )
    # keyframes hold the old qpos size; fdi's controller compensates gravity, not gravcomp
    for element in [*spec.actuators, *spec.tendons, *spec.equalities, *spec.keys]:
        spec.delete(element)
    for body in spec.bodies:
        body.gravcomp = 0.0
    for name in joints:
        if name not in pairs:
            spec.delete(joints[name])
        elif not limits:
            joints[name].limited = mj.mjtLimited.mjLIMITED_FALSE
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = getattr(mj.mjtIntegrator, f"mjINT_{integrator.upper()}")
    opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_ACTUATION)
    if not cfg.collisions:
        opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONTACT)
    mm = _compile(spec, path.name)
    g, g_urdf = np.array(mm.opt.gravity), np.asarray(model.gravity.linear, dtype=float)
    if np.abs(g - g_urdf).max() > 1e-9:
        raise ConfigError(
            f"plant.mjcf: {path.name}'s gravity is {g.tolist()} m/s^2, robot.gravity "
            f"{g_urdf.tolist()}: the world the observer models must be the plant's; set one "
            "to the other"
        )
    by_urdf = {u: name for name, u in pairs.items()}
    ids = [mm.joint(by_urdf[u]).id for u in urdf]
    J = joint_map(robot, mm.jnt_qposadr[ids], mm.jnt_dofadr[ids])
    bodies = [int(mm.jnt_bodyid[i]) for i in ids]
    frames = _frames(robot, mm, J, bodies, path.name)
    ee = model.frames[robot.frame_id]
    for j, (b, X) in enumerate(zip(bodies, frames, strict=True), start=1):
        ref = spec.body(mm.body(b).name).add_body(
            name=f"fdi_j{j}", pos=X.translation, quat=quaternion(X.rotation)
        )
        if j == ee.parentJoint:
            sensor = ref.add_body(
                name=SENSOR_BODY,
                pos=ee.placement.translation,
                quat=quaternion(ee.placement.rotation),
            )
            sensor.add_site(name=SENSOR_SITE)
    site = mj.mjtObj.mjOBJ_SITE
    spec.add_sensor(name="force", type=mj.mjtSensor.mjSENS_FORCE, objtype=site, objname=SENSOR_SITE)
    spec.add_sensor(
        name="torque", type=mj.mjtSensor.mjSENS_TORQUE, objtype=site, objname=SENSOR_SITE
    )
    mm = _compile(spec, path.name)
    locked = tuple(name for name in joints if name not in pairs)
    return MujocoArm(mm, J, tuple(f"fdi_j{j}" for j in range(1, model.njoints)), locked)


def _compile(spec: Any, name: str) -> Any:
    try:
        return spec.compile()
    except Exception as exc:
        raise ConfigError(f"plant.mjcf: MuJoCo could not compile {name}: {exc}") from exc


def _pose(md: Any, body: int) -> pin.SE3:
    return pin.SE3(md.xmat[body].reshape(3, 3).copy(), md.xpos[body].copy())


def _frames(robot: Robot, mm: Any, J: JointMap, bodies: list[int], name: str) -> list[pin.SE3]:
    """Each Pinocchio joint's frame in its MuJoCo body, matched at one random posture and
    checked at two more; a ConfigError where the MJCF does not move as the URDF.

    The poses are compared in the frame of the body the first joint hangs from, the arm's
    base, which may sit anywhere in MuJoCo's world (a scene's table) but not turned: the
    person's force, the contact and the sensor's reading are in the world's axes, which
    must be the URDF's."""
    mj = import_mujoco()
    md = mj.MjData(mm)
    data = pin.Data(robot.model)
    rng = np.random.default_rng(0)
    lo, hi = angle_box(robot, J)
    q = np.zeros(robot.nq)
    base = int(mm.body_parentid[bodies[0]])
    if int(mm.body_weldid[base]) != 0:  # it moves: a wrong map, which the check below says
        base = 0
    mj.mj_kinematics(mm, md)  # the base is welded to the world: one pose for every posture
    bMo = _pose(md, base).inverse()
    turned = float(np.linalg.norm(pin.log3(bMo.rotation)))
    if turned > FRAME_TOLERANCE:
        raise ConfigError(
            f"plant.mjcf: {name} turns the arm's base (body {mm.body(base).name!r}) by "
            f"{turned:.3g} rad in MuJoCo's world, expected within {FRAME_TOLERANCE:g}: "
            "the person's force, the contact and the sensor are in the world's axes, "
            "which must be the URDF's; place the base unturned (anywhere)"
        )
    rel: list[pin.SE3] = []
    for trial in range(3):
        md.qpos[J.iv] = rng.uniform(lo, hi)
        to_pinocchio(J, md.qpos, q)
        mj.mj_kinematics(mm, md)
        pin.forwardKinematics(robot.model, data, q)
        for k, b in enumerate(bodies):
            X = bMo * _pose(md, b)
            oMi = data.oMi[k + 1]
            if trial == 0:
                rel.append(X.inverse() * oMi)
                continue
            err = (X * rel[k]).inverse() * oMi
            dist, angle = (
                float(np.linalg.norm(err.translation)),
                float(np.linalg.norm(pin.log3(err.rotation))),
            )
            if max(dist, angle) > FRAME_TOLERANCE:
                raise ConfigError(
                    f"plant.mjcf: {name} does not move as {robot.name}'s URDF: joint "
                    f"{robot.model.names[k + 1]!r}'s frame is {1e3 * dist:.3g} mm and "
                    f"{angle:.3g} rad from the URDF's at a test posture, expected within "
                    f"{FRAME_TOLERANCE:g}; check plant.joint_map, and that the body the "
                    "first joint hangs from is the URDF's root link"
                )
    return rel
