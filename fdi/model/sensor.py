"""The wrist force/torque sensor: from its reading, in its own frame and sign, to the force
fdi's observer takes, in the task axes with the sign of the paper's Eq. (1).

A reading ``(fx, fy, fz, tx, ty, tz)`` [N, N m] is the wrench at the sensor's origin,
expressed in the sensor frame S (a frame of the URDF). Converting it, at configuration q:

1. the tare offset is subtracted (``tare``, in S);
2. the sign convention: ``wrench_on_sensor`` (what most sensors report: the wrench the tool
   side applies to the sensor) is negated into the wrench the arm exerts through the
   sensor, fdi's ``f_ext``; ``wrench_by_arm`` is taken as it is;
3. the tool's weight (``tool.mass`` [kg] at ``tool.com`` [m] in S) is removed: the arm
   holds the tool up with -m g at the tool's centre of mass, which is not an interaction;
4. the wrench is moved to the end-effector frame's origin and rotated to the world axes
   (the task frame of docs/model.md): F = R_S f, M = R_S tau + (p_S - p_E) x F, and the
   task's rows kept.

``frame: task`` means the reading is already in the task axes with fdi's sign (what
``fdi-sim`` writes): then the columns are those of the task axes only, and nothing is done.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError, ModelError
from ..core.frozen import record
from ..core.jit import as_array, kernel
from .robot import Robot, frame_id

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "CONVENTIONS",
    "TASK_FRAME",
    "WRENCH",
    "SensorConfig",
    "SensorModel",
    "SensorParams",
    "sensor_wrench",
]

WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")  # the columns of a reading, [N] and [N m]
TASK_FRAME = "task"
CONVENTIONS = ("wrench_on_sensor", "wrench_by_arm")


@record
class SensorConfig:
    """The wrist sensor. frame: a URDF frame, or 'task'; reports: one of CONVENTIONS;
    tool_mass [kg] and tool_com (3,) [m] in the sensor frame; tare (6,) [N, N m] in the
    sensor frame, subtracted from every reading."""

    frame: str = TASK_FRAME
    reports: str = "wrench_by_arm"
    tool_mass: float = 0.0
    tool_com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) [m]
    tare: np.ndarray = field(default_factory=lambda: np.zeros(6))  # (6,) [N, N m]

    @classmethod
    def parse(cls, sec: Section) -> SensorConfig:
        """The ``sensor`` section; an absent one is ``frame: task``."""
        frame = sec.string("frame", TASK_FRAME)
        if frame == TASK_FRAME:
            reports = sec.choice("reports", ("wrench_by_arm",), "wrench_by_arm")
        elif not sec.has("reports"):  # a real sensor: say which, there is no safe default
            raise ConfigError(
                f"{sec.key('reports')}: missing; a sensor in a URDF frame must say what it "
                "reports: wrench_on_sensor (the wrench the tool side applies to the sensor, "
                "as most sensors do) or wrench_by_arm (the wrench the arm exerts through it)"
            )
        else:
            reports = sec.choice("reports", CONVENTIONS)
        tool = sec.section("tool", required=False)
        cfg = cls(
            frame=frame,
            reports=reports,
            tool_mass=tool.number("mass", 0.0, nonneg=True),
            tool_com=tool.vector("com", 3, 0.0),
            tare=sec.vector("tare", 6, 0.0),
        )
        tool.done()
        sec.done()
        if frame == TASK_FRAME and (cfg.tool_mass > 0 or np.any(cfg.tare != 0)):
            raise ConfigError(
                f"{sec.key('frame')}: a tool or a tare needs the sensor's frame (a URDF "
                "frame), not 'task'"
            )
        return cfg


class SensorParams(NamedTuple):
    """One sensor on one arm, as ``sensor_wrench`` reads it."""

    in_task: bool  # the reading is already the task force (``frame: task``)
    joint: int  # the sensor frame's parent joint
    R: np.ndarray  # (3, 3) the sensor frame in that joint's frame
    p: np.ndarray  # (3,) [m]
    sign: float  # -1 for wrench_on_sensor, 1 for wrench_by_arm
    tare: np.ndarray  # (6,) [N, N m] in the sensor frame
    tool_mass: float  # [kg]
    tool_com: np.ndarray  # (3,) [m] in the sensor frame
    gravity: np.ndarray  # (3,) [m/s^2] world
    rows: np.ndarray  # (m,) int64: the task rows of the 6-D wrench
    s: np.ndarray  # (4, 3) scratch: the wrench's force and moment, the frame's R^T g, position


@kernel
def sensor_wrench(
    P: SensorParams,
    oR: np.ndarray,
    op: np.ndarray,
    pos_e: np.ndarray,
    reading: np.ndarray,
    out: np.ndarray,
) -> None:
    """The task force out (m,) [N, N m] from a reading (6,), or (m,) when ``P.in_task``;
    oR (3, 3), op (3,): the world placement of the sensor's parent joint; pos_e (3,): the
    end-effector frame's origin [m]. Steps 1-4 of this module's docstring."""
    m = out.shape[0]
    if P.in_task:
        for k in range(m):
            out[k] = reading[k]
        return
    R0, p0, s = P.R, P.p, P.s
    F, M, hold, d = s[0], s[1], s[2], s[3]
    # the sensor frame in the world: R = oR R0, its origin op + oR p0; hold = -m R^T g
    for r in range(3):
        x = op[r]
        for c in range(3):
            x += oR[r, c] * p0[c]
        d[r] = x - pos_e[r]
    for c in range(3):
        g = 0.0
        for r in range(3):
            rc = oR[r, 0] * R0[0, c] + oR[r, 1] * R0[1, c] + oR[r, 2] * R0[2, c]
            g += rc * P.gravity[r]
        hold[c] = -P.tool_mass * g
    cx, cy, cz = P.tool_com[0], P.tool_com[1], P.tool_com[2]
    hx, hy, hz = hold[0], hold[1], hold[2]
    mom0 = P.sign * (reading[3] - P.tare[3]) - (cy * hz - cz * hy)
    mom1 = P.sign * (reading[4] - P.tare[4]) - (cz * hx - cx * hz)
    mom2 = P.sign * (reading[5] - P.tare[5]) - (cx * hy - cy * hx)
    f0 = P.sign * (reading[0] - P.tare[0]) - hx
    f1 = P.sign * (reading[1] - P.tare[1]) - hy
    f2 = P.sign * (reading[2] - P.tare[2]) - hz
    for r in range(3):
        a0 = oR[r, 0] * R0[0, 0] + oR[r, 1] * R0[1, 0] + oR[r, 2] * R0[2, 0]
        a1 = oR[r, 0] * R0[0, 1] + oR[r, 1] * R0[1, 1] + oR[r, 2] * R0[2, 1]
        a2 = oR[r, 0] * R0[0, 2] + oR[r, 1] * R0[1, 2] + oR[r, 2] * R0[2, 2]
        F[r] = a0 * f0 + a1 * f1 + a2 * f2
        M[r] = a0 * mom0 + a1 * mom1 + a2 * mom2
    # the moment about the end effector's origin: M + (p_S - p_E) x F
    M[0] += d[1] * F[2] - d[2] * F[1]
    M[1] += d[2] * F[0] - d[0] * F[2]
    M[2] += d[0] * F[1] - d[1] * F[0]
    for k in range(m):
        row = P.rows[k]
        out[k] = F[row] if row < 3 else M[row - 3]


def sensor_params(robot: Robot, cfg: SensorConfig) -> SensorParams:
    """The parameters of ``cfg`` on ``robot`` (its frame checked by ``SensorModel``)."""
    rows = np.array(robot.rows, dtype=np.int64)
    if cfg.frame == TASK_FRAME:
        z3 = np.zeros(3)
        return SensorParams(
            True,
            0,
            np.eye(3),
            z3,
            1.0,
            np.zeros(6),
            0.0,
            z3.copy(),
            z3.copy(),
            rows,
            np.zeros((4, 3)),
        )
    frame = robot.model.frames[frame_id(robot.model, cfg.frame)]
    return SensorParams(
        False,
        int(frame.parentJoint),
        np.array(frame.placement.rotation, dtype=float, copy=True),
        np.array(frame.placement.translation, dtype=float, copy=True),
        -1.0 if cfg.reports == "wrench_on_sensor" else 1.0,
        as_array(cfg.tare),
        float(cfg.tool_mass),
        as_array(cfg.tool_com),
        np.array(robot.model.gravity.linear, dtype=float),
        rows,
        np.zeros((4, 3)),
    )


class SensorModel:
    """The conversion of one sensor on one arm; ``to_task(q, reading)`` per sample, through
    the one kernel ``sensor_wrench`` that ``fdi.Diagnoser`` compiles into its step."""

    def __init__(self, robot: Robot, cfg: SensorConfig) -> None:
        self.robot, self.cfg = robot, cfg
        self.in_task = cfg.frame == TASK_FRAME
        if self.in_task:
            self.columns = tuple(WRENCH[r] for r in robot.rows)
        else:
            if not robot.model.existFrame(cfg.frame):
                names = ", ".join(f.name for f in robot.model.frames)
                raise ModelError(
                    f"sensor.frame: no frame {cfg.frame!r} in the model; frames: {names}"
                )
            self.columns = WRENCH
        self.params = sensor_params(robot, cfg)
        self._data = robot.model.createData()

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()
    ) -> SensorModel:
        """From a config file's ``robot`` and ``sensor`` sections (``key.path=value``
        overrides applied first); no ``sensor`` section is ``frame: task``."""
        from .spec import load_sections  # the spec imports the robot, as this module does

        s = load_sections(path, overrides)  # YAML only when a file is read
        return cls(s.robot, SensorConfig.parse(s.top.section("sensor", required=False)))

    def to_reading(self, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        """What the sensor reads (len(columns),) at q when the task force is f (m,), with
        no moment about the end effector on the axes the task does not hold: ``to_task``
        run backwards, through Pinocchio's force action (an independent path, so that
        each checks the other), for making a log as a real sensor would write it."""
        f = np.asarray(f, dtype=float)
        if self.in_task:
            return f.copy()
        model, data, cfg = self.robot.model, self._data, self.cfg
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        S = data.oMf[frame_id(model, cfg.frame)]
        E = data.oMf[self.robot.frame_id]
        wrench = np.zeros(6)
        wrench[list(self.robot.rows)] = f
        by_arm = pin.SE3(S.rotation, S.translation - E.translation).actInv(pin.Force(wrench))
        hold = -cfg.tool_mass * (S.rotation.T @ model.gravity.linear)  # in S, at the com
        by_arm = by_arm + pin.SE3(np.eye(3), cfg.tool_com).act(pin.Force(hold, np.zeros(3)))
        sign = -1.0 if cfg.reports == "wrench_on_sensor" else 1.0
        return np.asarray(sign * by_arm.vector + cfg.tare, dtype=float)

    def to_task(self, q: np.ndarray, reading: np.ndarray) -> np.ndarray:
        """The force f (m,) [N, N m] of the observer from a reading (len(columns),) at q."""
        reading = as_array(np.asarray(reading, dtype=float))
        out = np.zeros(self.robot.m)
        if self.in_task:
            out[:] = reading
            return out
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        oM = data.oMi[self.params.joint]
        pos_e = pin.updateFramePlacement(model, data, self.robot.frame_id).translation
        sensor_wrench(
            self.params,
            as_array(oM.rotation),
            as_array(oM.translation),
            as_array(pos_e),
            reading,
            out,
        )
        return out
