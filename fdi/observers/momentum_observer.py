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
from .pi_params import StreamPolicy
from .samples import SampleIntake, plausible, sample_limits

__all__ = ["ContactEstimate", "ContactObserver"]


class ContactEstimate(NamedTuple):
    """The momentum observer at one sample.

    t [s]; residual (n,) [N m]: external torque the sensor does not explain; bound (n,)
    [N m]; ratio: max_i |residual_i| / ((1 + margin) bound_i); alarm: the ratio crossed 1
    (latched) and alarm_time [s]; now: this sample's diagnosis; diagnosis, diagnosis_time,
    contact_link: the declared one so far (``fdi.observers.momentum_params.outcome``);
    valid: False for a skipped sample; gap: the period before it was longer than
    ``stream.max_gap``, and the observer restarted its filter on it (keeping its alarm and
    diagnosis); sensor_ok: False once ``stream.invalid_limit`` samples in a row were
    invalid, until ``acknowledge``."""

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
    gap: bool = False
    sensor_ok: bool = True


class ContactObserver:
    """The generalized-momentum observer of ``cfg`` on ``robot`` (the nominal arm), fed one
    sample at a time with the caller's clock. Its samples are checked as the
    ``FaultObserver``'s are (``fdi.observers.samples``, the same ``policy``): a wrong shape,
    a value that is not a real number, a time that is not finite or does not increase is
    an FdiError; a NaN, an inf or an implausible value is skipped and flagged."""

    def __init__(
        self,
        robot: Robot,
        cfg: MomentumConfig,
        dt: float = 1.0e-3,
        policy: StreamPolicy | None = None,
    ) -> None:
        self.robot = robot
        self.n, self.m = robot.nv, robot.m
        self.params = momentum_params(cfg, robot, dt)
        self.policy = policy if policy is not None else StreamPolicy()
        self._limits = sample_limits(robot, self.policy)
        self._in = SampleIntake(robot.nq, self.n, self.m)
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next sample starts the observer afresh."""
        self.state = new_momentum_state(self.n, self.m, len(self.params.links))
        self._t: float | None = None  # the last valid sample's time [s]
        self._in.forget()
        self._valid, self._gap = True, False
        self._invalid_run, self._sensor_ok = 0, True

    def acknowledge(self) -> None:
        """Clear the alarm, the declared diagnosis and the sensor-health flag (after the
        cause was dealt with); the residual and its bound are kept."""
        sc = self.state.scal
        sc[ALARM] = sc[LATCHED] = sc[STREAK_CODE] = sc[STREAK_LEN] = 0.0
        sc[ALARM_TIME] = sc[LATCH_TIME] = math.nan
        self._invalid_run, self._sensor_ok = 0, True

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
        t = self._in.take(t, q, v, tau, f)
        q, v, f, tau_a = self._in.q, self._in.v, self._in.f, self._in.tau
        if tau is None:
            tau_a[:] = 0.0
        h = 0.0 if self._t is None else t - self._t
        self._gap = self._t is not None and h > self.policy.max_gap
        first = self._t is None or tau is None or self._gap
        self._valid = plausible(self._limits, q, v, tau_a, f, tau is not None)
        if not self._valid:
            self._gap = False
            self._invalid_run += 1
            if self._invalid_run >= self.policy.invalid_limit:
                self._sensor_ok = False
            return self.estimate(t)
        T = terms if terms is not None else self.robot.terms(q, v, joints=True)
        momentum_step(self.params, self.state, T, t, h, v, tau_a, f, first)
        self._t = t
        self._invalid_run = 0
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
            self._gap,
            self._sensor_ok,
        )
