"""The impedance controller for a user's own loop: ``ImpedanceController.step`` once per
period, the same compiled ``controller_step`` that both simulation engines run."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.jit import as_array
from ..model.rigid_body import Terms
from ..model.robot import Robot
from .controller import (
    SATURATED,
    SIGMA_MIN,
    SINGULAR,
    ControllerConfig,
    controller_params,
    controller_step,
    new_controller_state,
)
from .trajectory import Reference

__all__ = ["ControlOutput", "ImpedanceController"]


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
