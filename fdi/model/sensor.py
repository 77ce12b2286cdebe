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

from dataclasses import field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError, ModelError
from ..core.frozen import record
from .robot import Robot

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["CONVENTIONS", "TASK_FRAME", "WRENCH", "SensorConfig", "SensorModel"]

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


class SensorModel:
    """The conversion of one sensor on one arm; ``to_task(q, reading)`` per sample."""

    def __init__(self, robot: Robot, cfg: SensorConfig) -> None:
        self.robot, self.cfg = robot, cfg
        self.in_task = cfg.frame == TASK_FRAME
        if self.in_task:
            self.columns = tuple(WRENCH[r] for r in robot.rows)
            return
        if not robot.model.existFrame(cfg.frame):
            names = ", ".join(f.name for f in robot.model.frames)
            raise ModelError(f"sensor.frame: no frame {cfg.frame!r} in the model; frames: {names}")
        self.columns = WRENCH
        self._fid = robot.model.getFrameId(cfg.frame)
        self._data = robot.model.createData()
        self._sign = -1.0 if cfg.reports == "wrench_on_sensor" else 1.0
        self._gravity = np.array(robot.model.gravity.linear, dtype=float)  # world [m/s^2]

    def to_task(self, q: np.ndarray, reading: np.ndarray) -> np.ndarray:
        """The force f (m,) [N, N m] of the observer from a reading (len(columns),) at q."""
        reading = np.asarray(reading, dtype=float)
        if self.in_task:
            return reading.copy()
        model, data, cfg = self.robot.model, self._data, self.cfg
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        S = data.oMf[self._fid]
        E = data.oMf[self.robot.frame_id]
        R = S.rotation
        w = self._sign * (reading - cfg.tare)  # the wrench the arm exerts, in S
        # the arm holds the tool up: -m g at the centre of mass, in S
        hold = -cfg.tool_mass * (R.T @ self._gravity)
        force = w[:3] - hold
        moment = w[3:] - np.cross(cfg.tool_com, hold)
        F = R @ force
        M = R @ moment + np.cross(S.translation - E.translation, F)
        return np.concatenate([F, M])[list(self.robot.rows)]
