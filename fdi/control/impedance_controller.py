"""The impedance controller for a user's own loop, the same compiled ``controller_step``
that both simulation engines run: ``update(t, q, v, f)`` once per period, with the
reference of the config's trajectory anchored at the first sample's pose, or ``step`` with
the caller's own model terms and reference.

With ``fdi.Diagnoser`` beside it, a user's plant (a simulator, a real arm) runs the paper's
whole scheme: the diagnoser's ``corrected`` force (the estimate subtracted once a sensor
fault is confirmed) drives the controller (docs/integrators.md, "Your own loop").
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..core.errors import FdiError
from ..core.jit import as_array, entry_point
from ..core.schema import Section
from ..model import rigid_body
from ..model.rigid_body import Terms
from ..model.robot import Robot
from ..model.spec import load_sections
from ..model.terms_check import TermsCheck
from .controller import (
    SATURATED,
    SIGMA_MIN,
    SINGULAR,
    ControllerConfig,
    controller_params,
    controller_step,
    new_controller_state,
)
from .trajectory import TRAJECTORIES, Hold, Reference, Trajectory, reference

DEFAULT_PERIOD = 1.0e-3  # [s] without simulation.dt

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

    posture: the null-space target configuration (nq,), used only when n > m (None: the
    first sample's configuration); trajectory: the reference ``update`` follows (None:
    hold the first sample's pose).
    """

    def __init__(
        self,
        robot: Robot,
        cfg: ControllerConfig,
        dt: float,
        posture: np.ndarray | None = None,
        trajectory: Trajectory | None = None,
    ) -> None:
        if not (isinstance(dt, float | int) and math.isfinite(dt) and dt > 0):
            raise FdiError(f"ImpedanceController: dt = {dt!r}, expected a period > 0 [s]")
        self.robot = robot
        self.cfg = cfg
        self.dt = float(dt)
        self.params = controller_params(cfg, self.dt, robot.nv, robot.m, robot.rotations)
        self.state = new_controller_state(robot.nv, robot.m)
        self.posture = None if posture is None else np.array(posture, dtype=float)
        self._posture_given = posture is not None
        self.trajectory = trajectory if trajectory is not None else Hold(np.zeros(robot.m))
        self._R_eye = np.eye(3)
        n, m = robot.nv, robot.m
        self._ref = Reference(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((3, 3)))
        self._traj_p: np.ndarray | None = None  # anchored at the first update
        self._t0 = math.nan
        self._q, self._v, self._f, self._f_ff = (
            np.zeros(robot.nq),
            np.zeros(n),
            np.zeros(m),
            np.zeros(m),
        )
        self._dq_post = np.zeros(n)
        r = self._ref  # the trajectory's kernel, compiled here (the first update may be live)
        self._reference = entry_point(
            reference, int(self.trajectory.code), np.zeros(1), 0.0, r.p, r.dp, r.ddp, r.R
        )
        self._ctrl: Any = None  # controller_step's entry point, for the terms' types
        self._check_terms = TermsCheck(n, m, None, "ImpedanceController.update")
        self._rb = robot.compiled
        if self._rb is not None:
            self._work = rigid_body.new_work(self._rb)
            self._terms = rigid_body.new_terms(n, m)
            self._kin = entry_point(
                rigid_body.terms, self._rb, self._work, self._q, self._v, self._terms, False
            )
            # compiled (or loaded) here, not at the first update, which may be inside a
            # live loop; a Diagnoser's terms are of the same types
            self._ctrl = entry_point(controller_step, *self._ctrl_args(self._terms))

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()
    ) -> ImpedanceController:
        """From a config file's ``robot``, ``controller`` and ``trajectory`` sections, the
        period ``simulation.dt`` (else 1 ms) and the null-space posture ``initial.q``
        (else the first sample's); ``key.path=value`` overrides applied first."""
        s = load_sections(path, overrides)  # YAML only when a file is read
        robot = s.robot
        cfg = ControllerConfig.parse(s.top.section("controller"), robot)
        trajectory = TRAJECTORIES.parse(
            s.top.section("trajectory", required=False), robot.dims, "hold"
        )
        sim = s.top.raw("simulation") or {}
        dt = Section({"dt": sim.get("dt", DEFAULT_PERIOD)}, "simulation", s.top.base).number(
            "dt", positive=True
        )
        init = s.top.raw("initial") or {}
        posture = None
        if "q" in init:
            angles = Section({"q": init["q"]}, "initial", s.top.base).vector(
                "q", robot.nv, broadcast=False
            )
            posture = robot.integrate(robot.neutral(), np.array(angles))
        return cls(robot, cfg, dt, posture, trajectory)

    @property
    def filter_state(self) -> np.ndarray:
        """(p_f, dp_f) of the impedance filter, (2m,)."""
        return self.state.z

    def reset(self) -> None:
        """Zero the impedance filter; the next ``update`` anchors the reference afresh."""
        self.state.z[:] = 0.0
        self._traj_p, self._t0 = None, math.nan
        if not self._posture_given:
            self.posture = None

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        f: np.ndarray,
        f_feedforward: np.ndarray | None = None,
        terms: Terms | None = None,
    ) -> np.ndarray:
        """The torque (n,) [N m] for the period starting at t [s], the state measured now
        and f (m,) [N]: the force driving the impedance filter (a ``Diagnoser``'s
        ``corrected``); f_feedforward (m,): the force in J^T f of Eq. (9), f if None.
        The trajectory's clock starts at the first call. terms: the model terms at (q, v)
        if the caller has them (``Diagnoser.terms`` after its step on the same sample).
        Returns a view, valid until the next call; ``output()`` has the rest."""
        if terms is not None:  # before anything is written: a refused call changes nothing
            terms = self._check_terms(terms)
        for name, x, buf in (("q", q, self._q), ("v", v, self._v), ("f", f, self._f)):
            a = np.asarray(x)
            if a.shape != buf.shape or a.dtype.kind not in "fiu":
                raise FdiError(
                    f"ImpedanceController.update: {name} has shape {a.shape} and dtype "
                    f"{a.dtype}, expected {buf.shape} real numbers"
                )
            buf[...] = a
        if f_feedforward is None:
            self._f_ff[:] = self._f
        else:
            self._f_ff[:] = np.asarray(f_feedforward, dtype=float)
        if terms is None:
            if self._rb is None:
                terms = self.robot.terms(self._q, self._v)
            else:
                if not self._kin(self._rb, self._work, self._q, self._v, self._terms, False):
                    raise FdiError("ImpedanceController.update: M is not positive definite at q")
                terms = self._terms
        if self._traj_p is None:  # anchored at the first sample's pose, as the simulator's
            self._traj_p = as_array(self.trajectory.params(terms.p, terms.R, self.robot.rotations))
            self._t0 = float(t)
            if self.posture is None:
                self.posture = self._q.copy()
        r = self._ref
        self._reference(
            int(self.trajectory.code), self._traj_p, float(t) - self._t0, r.p, r.dp, r.ddp, r.R
        )
        if self.robot.nv > self.robot.m and self.posture is not None:
            self._dq_post[:] = self.robot.difference(self._q, self.posture)
        if self._ctrl is None:
            self._ctrl = entry_point(controller_step, *self._ctrl_args(terms))
        self._ctrl(*self._ctrl_args(terms))
        return self.state.tau

    def _ctrl_args(self, terms: Terms) -> tuple[object, ...]:
        r = self._ref
        return (
            self.params, self.state, terms, r.p, r.dp, r.ddp, r.R, self._v, self._dq_post,
            self._f, self._f_ff,
        )  # fmt: skip

    def output(self) -> ControlOutput:
        """The outputs of the last step (copies)."""
        S = self.state
        return ControlOutput(
            S.tau.copy(),
            S.xi.copy(),
            S.dxi.copy(),
            float(S.flags[SIGMA_MIN]),
            bool(S.flags[SINGULAR]),
            bool(S.flags[SATURATED]),
            S.error.copy(),
        )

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
        if self.posture is None:
            self.posture = np.array(q, dtype=float)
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
        return self.output()
