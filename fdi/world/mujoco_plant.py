"""The true arm in MuJoCo: a plant fdi did not write, for validating a config before
trusting it on a robot (``plant.engine: mujoco``, docs/model.md "MuJoCo").

MuJoCo integrates the arm of ``fdi.world.mujoco_model.mjcf`` with its own dynamics, its
friction-loss (or fdi's tanh law, ``fdi.world.mujoco_friction``) and joint-limit
constraints and its RK4 (``Euler``, semi-implicit, for
``plant.integrator: semi_implicit``), ``substeps`` steps per control
period with the controller's torque held in ``qfrc_applied``. The person's force and the
``contact`` section are world forces applied through ``xfrc_applied`` at their points (the
end-effector frame's origin on the massless sensor body; the contact point on its link),
re-evaluated at the start of every MuJoCo step. The force the loop senses is not computed
from the model: it is MuJoCo's force and torque sensor at the wrist, read at the sample and
converted by ``fdi.model.sensor.sensor_wrench`` from MuJoCo's convention (the wrench the
arm exerts on the sensor's body, in the site's frame: ``reports: wrench_by_arm``), the
conversion real logs go through.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

import numpy as np

from ..core.jit import as_array, entry_point, kernel, subkernel
from ..model.robot import Robot
from ..model.sensor import SensorConfig, sensor_params, sensor_wrench
from .contact import ContactParams, contact_force
from .interaction import interaction_force
from .mujoco_friction import PassiveFriction
from .mujoco_model import (
    SENSOR_BODY,
    SENSOR_SITE,
    MujocoArm,
    generated_arm,
    import_mujoco,
    mjcf,
    to_mujoco,
    to_pinocchio,
)
from .mujoco_user import user_arm
from .plant import PlantParams
from .plant_config import PlantConfig

__all__ = ["MujocoPlant", "contact_wrench", "tool_wrench"]


@kernel
def tool_wrench(
    code: int,
    params: np.ndarray,
    t: float,
    p: np.ndarray,
    dp: np.ndarray,
    rows: np.ndarray,
    at: np.ndarray,
    com: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
) -> None:
    """out (6,): the person's wrench on the arm at t (-f_ext, Eq. (1)'s sign: force, then
    moment about the body's centre of mass com (3,)), applied at the point ``at`` (3,)
    [m, world]; f (m,): f_ext, written. p, dp (m,): the end effector's task state."""
    interaction_force(code, params, t, p, dp, f)
    for i in range(6):
        out[i] = 0.0
    for k in range(f.shape[0]):
        out[rows[k]] = -f[k]
    _moment(at, com, out)


@kernel
def contact_wrench(
    C: ContactParams,
    t: float,
    R: np.ndarray,
    origin: np.ndarray,
    com: np.ndarray,
    scratch: np.ndarray,
    out: np.ndarray,
) -> None:
    """out (6,): the contact's force on its link at t and its moment about the link's
    centre of mass com (3,); R (3, 3), origin (3,): the link's world placement."""
    contact_force(C, t, scratch, out[:3])
    for i in range(3):
        out[3 + i] = 0.0
        s = origin[i]
        for j in range(3):
            s += R[i, j] * C.point[j]
        scratch[i] = s
    _moment(scratch, com, out)


@subkernel
def _moment(at: np.ndarray, com: np.ndarray, out: np.ndarray) -> None:
    """out[3:] += (at - com) x out[:3]: a force at ``at`` as a wrench about com."""
    ax, ay, az = at[0] - com[0], at[1] - com[1], at[2] - com[2]
    out[3] += ay * out[2] - az * out[1]
    out[4] += az * out[0] - ax * out[2]
    out[5] += ax * out[1] - ay * out[0]


class MujocoPlant:
    """The arm ``robot`` (the true one: its masses as the plant has them) in MuJoCo.

    force: the interaction (kind code, parameters (k,), reads the arm's state), as the
    loop's ``LoopParams`` holds it; dt: the control period [s].
    """

    def __init__(
        self,
        robot: Robot,
        cfg: PlantConfig,
        params: PlantParams,
        force: tuple[int, np.ndarray, bool],
        dt: float,
        q0: np.ndarray,  # (nq,)
        v0: np.ndarray,  # (n,)
    ) -> None:
        mj = import_mujoco()
        self._mj = mj
        n, m = robot.nv, robot.m
        self.robot, self.params, self.substeps = robot, params, params.substeps
        timestep = dt / params.substeps
        integrator = "Euler" if params.semi_implicit else "RK4"
        self.xml: str | None = None
        loss = params.coulomb and cfg.coulomb_law == "frictionloss"
        if cfg.mujoco.mjcf is None:
            armature = np.zeros(n) if cfg.armature is None else np.asarray(cfg.armature, float)
            self.xml = mjcf(
                robot,
                timestep=timestep,
                # one magnitude per joint: MuJoCo's friction loss is symmetric
                frictionloss=params.mean if loss else np.zeros(n),
                armature=armature,
                limits=cfg.joint_limits,
                integrator=integrator,
            )
            arm = generated_arm(robot, self.xml)
        else:
            arm = user_arm(
                robot, cfg.mujoco, timestep=timestep, integrator=integrator, limits=cfg.joint_limits
            )
        self.arm: MujocoArm = arm
        self.model: Any = arm.model
        self._rk4 = integrator == "RK4"  # both kinds of arm are given fdi's integrator
        if int(self.model.opt.integrator) != int(
            mj.mjtIntegrator.mjINT_RK4 if self._rk4 else mj.mjtIntegrator.mjINT_EULER
        ):
            raise AssertionError("mujoco_plant: the model's integrator is not the plant's")
        self._pos_stage, self._vel_stage = (
            int(mj.mjtStage.mjSTAGE_POS),
            int(mj.mjtStage.mjSTAGE_VEL),
        )
        d = self.data = mj.MjData(self.model)
        # MjData's attributes make a new view at each access: a period takes them once here
        self._qpos, self._qvel, self._qfrc = d.qpos, d.qvel, d.qfrc_applied
        self._sensed = math.nan  # the time sense() applied the forces at, for this state
        self.joints = arm.joints
        self.q = np.array(q0, dtype=float)  # (nq,) Pinocchio's coordinates of qpos
        self.set_state(q0, v0)
        # fdi's tanh law as MuJoCo's passive force (plant.coulomb.law: tanh)
        self._friction = (
            PassiveFriction(mj, d, params, arm.joints.dof) if params.coulomb and not loss else None
        )
        self._force = (int(force[0]), as_array(force[1]), bool(force[2]))
        # views into MjData, whose buffers do not move: the kernels write and read them
        tool = self.model.body(SENSOR_BODY).id
        site = self.model.site(SENSOR_SITE).id
        link = self.model.body(arm.bodies[robot.model.frames[robot.frame_id].parentJoint - 1]).id
        self._tool = (d.xfrc_applied[tool], d.site_xpos[site], d.xipos[tool])
        self._link = (d.xmat[link].reshape(3, 3), d.xpos[link])
        C = params.contact
        b = self.model.body(arm.bodies[C.joint - 1]).id if C.joint > 0 else -1
        self._contact = (
            None if b < 0 else (d.xmat[b].reshape(3, 3), d.xpos[b], d.xipos[b], d.xfrc_applied[b])
        )
        adr = int(self.model.sensor("force").adr[0]), int(self.model.sensor("torque").adr[0])
        if adr[1] != adr[0] + 3:  # a user's MJCF may have sensors of its own before them
            raise AssertionError("mujoco_plant: the force and torque sensors are not adjacent")
        self._reading = d.sensordata[adr[0] : adr[0] + 6]
        # MuJoCo resets a blown-up state (to the initial one: finite) and counts a warning
        bad = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL")
        self._warnings = [d.warning[int(getattr(mj.mjtWarning, w))] for w in bad]
        self._sensor = sensor_params(robot, SensorConfig(robot.ee_frame, "wrench_by_arm"))
        self._rows = np.array(robot.rows, dtype=np.int64)
        self._f, self._p, self._dp = np.zeros(m), np.zeros(m), np.zeros(m)
        self._scratch, self._out = np.zeros(3), np.zeros(m)
        self._convert = entry_point(
            sensor_wrench, self._sensor, *self._link, self._tool[1], self._reading, self._out
        )
        code, fp, _ = self._force
        self._tool_wrench = entry_point(
            tool_wrench,
            code,
            fp,
            0.0,
            self._p,
            self._dp,
            self._rows,
            *self._tool[1:],
            self._f,
            self._tool[0],
        )
        self._contact_wrench = (
            None
            if self._contact is None
            else entry_point(
                contact_wrench, C, 0.0, *self._contact[:3], self._scratch, self._contact[3]
            )
        )

    @contextmanager
    def warnings_kept(self) -> Iterator[list[str]]:
        """MuJoCo's warnings, while inside, into the list yielded instead of to stderr and a
        MUJOCO_LOG.TXT in the working folder (MuJoCo's default); the handler before is put
        back on leaving, so code of the caller's using MuJoCo keeps its own."""
        mj = self._mj
        kept: list[str] = []
        before = mj.get_mju_user_warning()
        mj.set_mju_user_warning(kept.append)
        try:
            yield kept
        finally:
            mj.set_mju_user_warning(before)

    @contextmanager
    def acting(self) -> Iterator[list[str]]:
        """A run's context: ``warnings_kept``, and fdi's friction law installed in MuJoCo
        when the plant has it (``fdi.world.mujoco_friction``), once for the whole run
        rather than at each ``sense`` and ``step``, which install it when outside."""
        with ExitStack() as stack:
            kept = stack.enter_context(self.warnings_kept())
            if self._friction is not None:
                stack.enter_context(self._friction.acting())
            yield kept

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """The arm at q (nq,) in Pinocchio's coordinates, v (n,)."""
        to_mujoco(self.joints, q, self._qpos)
        self._qvel[self.joints.dof] = v
        self.q[:] = q
        self._sensed = math.nan

    @property
    def v(self) -> np.ndarray:
        """(n,) [rad/s or m/s]: Pinocchio's v from MuJoCo's qvel (qvel itself where they
        are the same)."""
        J = self.joints
        return self._qvel if J.same else self._qvel[J.dof]

    def _apply(self, t: float) -> None:
        """xfrc_applied at t from the kinematics in data: the person's force at the tool,
        the contact's at its point (world forces, as wrenches about each body's centre of
        mass, as MuJoCo takes them)."""
        code, fp, state = self._force
        if state:  # the person's force reads the end effector: Pinocchio's kinematics
            p, J = self.robot.kinematics(self.q)
            self._p[:], self._dp[:] = p, J @ self.v
        xfrc, at, com = self._tool
        self._tool_wrench(code, fp, t, self._p, self._dp, self._rows, at, com, self._f, xfrc)
        if self._contact_wrench is not None and self._contact is not None:
            R, origin, com_c, xfrc_c = self._contact
            self._contact_wrench(self.params.contact, t, R, origin, com_c, self._scratch, xfrc_c)

    def sense(self, t: float, out: np.ndarray) -> None:
        """The wrist sensor at t, converted to the task force out (m,) [N, N m] in fdi's
        sign: the state as it is, the forces applied at t."""
        if self._friction is not None and not self._friction.installed:
            with self._friction.acting():
                return self.sense(t, out)
        mj, d = self._mj, self.data
        # mj_forward in two parts: the forces are applied at the points the position
        # stage places (xfrc_applied enters only the acceleration stage and its sensors);
        # a user's MJCF's position sensors, which fdi does not read, are left unevaluated
        mj.mj_fwdPosition(self.model, d)
        self._apply(t)
        self._sensed = t
        mj.mj_forwardSkip(self.model, d, self._pos_stage, 0)
        oR, op = self._link
        self._convert(self._sensor, oR, op, self._tool[1], self._reading, out)

    def _step_after_sense(self) -> None:
        """``mj_step`` at the state sense() left, bit for bit: its forward pass runs only the
        acceleration stage, as the position and velocity stages (kinematics, mass matrix,
        constraints, bias forces) are those sense() computed for this very state and forces;
        only qfrc_applied changed since. The sensors are not evaluated again (sense() read
        them). docs/model.md, "One forward pass a sample, not two"."""
        mj, model, d = self._mj, self.model, self.data
        mj.mj_checkPos(model, d)
        mj.mj_checkVel(model, d)
        mj.mj_forwardSkip(model, d, self._vel_stage, 1)
        mj.mj_checkAcc(model, d)
        if self._rk4:
            mj.mj_RungeKutta(model, d, 4)
        else:
            mj.mj_Euler(model, d)

    def step(self, t: float, tau: np.ndarray, dt: float) -> bool:
        """One control period from t with tau (n,) [N m] held; False when the state blew
        up (MuJoCo then resets it to the initial state, with a warning)."""
        if self._friction is not None and not self._friction.installed:
            with self._friction.acting():
                return self.step(t, tau, dt)
        mj, model, d, J = self._mj, self.model, self.data, self.joints
        w0, w1, w2 = self._warnings
        before = w0.number + w1.number + w2.number
        if J.same:
            self._qfrc[:] = tau
        else:
            self._qfrc[:] = 0.0
            self._qfrc[J.dof] = tau
        h = dt / self.substeps
        for i in range(self.substeps):
            if i == 0 and self._sensed == t:
                self._step_after_sense()
            else:
                mj.mj_kinematics(model, d)
                self._apply(t + i * h)
                mj.mj_step(model, d)
            to_pinocchio(J, self._qpos, self.q)
        self._sensed = math.nan
        # MuJoCo checks the state and the acceleration in each step (and resets on a bad
        # one); a last step that overflows shows in the sum (a list's: numpy's small-array
        # reductions cost more than the step's arithmetic)
        finite = math.isfinite(sum(self._qpos.tolist()) + sum(self._qvel.tolist()))
        return w0.number + w1.number + w2.number == before and finite
