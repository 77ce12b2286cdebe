"""The momentum observer and its diagnosis behind the streaming interface, for a replayed
log or a real loop: ``ContactObserver.update(t, q, v, tau, f)`` once per sample, with the
caller's timestamps (each actual period is used), the same call as ``FaultObserver``.

Its maths is the one compiled step ``fdi.observers.momentum_kernel.momentum_step`` that the
simulator runs; the model terms come from Pinocchio (``Robot.terms`` with the joint
Jacobians) or from the caller. A sample with a NaN or inf is skipped and flagged
(``valid=False``), the state untouched; a time that does not increase is refused.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.errors import FdiError
from ..model.robot import Robot, Terms
from .momentum_kernel import momentum_step
from .momentum_params import (
    ALARM,
    ALARM_TIME,
    DIAGNOSES,
    INSTANT,
    LATCH_TIME,
    LATCHED,
    RATIO,
    STREAK_CODE,
    STREAK_LEN,
    MomentumConfig,
    momentum_params,
    new_momentum_state,
    outcome,
)

__all__ = ["ContactEstimate", "ContactObserver"]


class ContactEstimate(NamedTuple):
    """The momentum observer at one sample.

    t [s]; residual (n,) [N m]: external torque the sensor does not explain; bound (n,)
    [N m]; ratio: max_i |residual_i| / ((1 + margin) bound_i); alarm: the ratio crossed 1
    (latched) and alarm_time [s]; now: this sample's diagnosis; diagnosis, diagnosis_time,
    contact_link: the declared one so far (``fdi.observers.momentum_params.outcome``);
    valid: False for a skipped sample."""

    t: float
    residual: np.ndarray
    bound: np.ndarray
    ratio: float
    alarm: bool
    alarm_time: float | None
    now: str
    diagnosis: str
    diagnosis_time: float | None
    contact_link: str | None
    valid: bool = True


class ContactObserver:
    """The generalized-momentum observer of ``cfg`` on ``robot`` (the nominal arm)."""

    def __init__(self, robot: Robot, cfg: MomentumConfig, dt: float = 1.0e-3) -> None:
        self.robot = robot
        self.n, self.m = robot.nv, robot.m
        self.params = momentum_params(cfg, robot, dt)
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next sample starts the observer afresh."""
        self.state = new_momentum_state(self.n, self.m, len(self.params.links))
        self._t: float | None = None
        self._valid = True

    def acknowledge(self) -> None:
        """Clear the alarm and the declared diagnosis (after the cause was dealt with); the
        residual and its bound are kept."""
        sc = self.state.scal
        sc[ALARM] = sc[LATCHED] = sc[STREAK_CODE] = sc[STREAK_LEN] = 0.0
        sc[ALARM_TIME] = sc[LATCH_TIME] = math.nan

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
    ) -> ContactEstimate:
        """Take the sample at time t [s]: the state measured now, the torque that acted over
        the period that just ended (None on the first sample) and the force reading now.
        terms: ``robot.terms(q, v, joints=True)`` if the caller has it."""
        t = float(t)
        if not math.isfinite(t):
            raise FdiError(f"t: got {t!r}, expected a finite time [s]")
        if self._t is not None and t <= self._t:
            raise FdiError(f"t: got {t!r} after {self._t!r}, expected increasing times [s]")
        q, v, f = (np.asarray(x, dtype=float) for x in (q, v, f))
        first = self._t is None or tau is None
        tau_a = np.zeros(self.n) if tau is None else np.asarray(tau, dtype=float)
        for name, x, size in (("q", q, self.robot.nq), ("v", v, self.n), ("tau", tau_a, self.n)):
            if x.shape != (size,):
                raise FdiError(f"{name}: got shape {x.shape}, expected ({size},)")
        if f.shape != (self.m,):
            raise FdiError(f"f: got shape {f.shape}, expected ({self.m},)")
        self._valid = bool(
            np.all(np.isfinite(q))
            and np.all(np.isfinite(v))
            and np.all(np.isfinite(tau_a))
            and np.all(np.isfinite(f))
        )
        if self._valid:
            T = terms if terms is not None else self.robot.terms(q, v, joints=True)
            h = 0.0 if self._t is None else t - self._t
            momentum_step(self.params, self.state, T, t, h, v, tau_a, f, first)
            self._t = t
        return self.estimate(t)

    def estimate(self, t: float | None = None) -> ContactEstimate:
        """The outputs of the last sample taken, stamped t [s] (default: its own time; NaN
        before any sample)."""
        S = self.state
        sc = S.scal
        diagnosis, when, link = outcome(S, self.robot)
        alarm = sc[ALARM] != 0.0
        stamp = t if t is not None else (self._t if self._t is not None else math.nan)
        return ContactEstimate(
            float(stamp),
            S.r.copy(),
            S.b.copy(),
            float(sc[RATIO]),
            bool(alarm),
            float(sc[ALARM_TIME]) if alarm else None,
            DIAGNOSES[int(sc[INSTANT])],
            diagnosis,
            when,
            link,
            self._valid,
        )
