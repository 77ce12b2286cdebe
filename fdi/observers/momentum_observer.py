"""The momentum observer and its diagnosis behind the streaming interface, for a replayed
log or a real loop: ``ContactObserver.update(t, q, v, tau, f)`` once per sample, with the
caller's timestamps (each actual period is used), the same call as ``FaultObserver``.

Its maths is the one compiled step ``fdi.observers.momentum_kernel.momentum_step`` that the
simulator runs, called through its entry point (``fdi.core.jit.entry_point``) with the
compiled model terms the simulator uses; from Pinocchio (``Robot.terms`` with the joint
Jacobians) for an arm the compiled kernels do not handle, or from the caller. A sample
with a NaN or inf is skipped and flagged (``valid=False``), the state untouched; a time
that does not increase is refused.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.errors import ConfigError, FdiError
from ..core.jit import entry_point
from ..model import rigid_body
from ..model.robot import Robot, Terms
from ..model.spec import load_sections
from ..model.terms_check import TermsCheck
from .declarations import committed_count, declaration_report, new_warnings
from .discrimination import SENSOR_FAULT
from .estimates import ContactEstimate
from .momentum_kernel import momentum_step
from .momentum_params import (
    ALARM,
    ALARM_TIME,
    CONFIRMED,
    DIAGNOSES,
    HELD,
    INSTANT,
    RATIO,
    MomentumConfig,
    MomentumOutcome,
    contact_links,
    first_held,
    momentum_params,
    new_momentum_state,
    outcome,
    parse_momentum,
)
from .pi_config import observer_alone, observer_period
from .pi_params import StreamPolicy
from .samples import SampleIntake, plausible, sample_limits

__all__ = ["ContactObserver"]

log = logging.getLogger("fdi")


class ContactObserver:
    """The generalized-momentum observer of ``cfg`` on ``robot`` (the nominal arm), fed one
    sample at a time with the caller's clock. Its samples are checked as the
    ``FaultObserver``'s are (``fdi.observers.samples``, the same ``policy``): a wrong shape,
    a value that is not a real number, a time that is not finite or does not increase is
    an FdiError; a NaN, an inf or an implausible value is skipped and flagged. The first
    time the data break a declaration (force rate, F/T noise, velocity noise) it warns in
    one line on the ``fdi`` logger; ``declarations()`` reports all three."""

    def __init__(
        self,
        robot: Robot,
        cfg: MomentumConfig,
        dt: float = 1.0e-3,
        policy: StreamPolicy | None = None,
    ) -> None:
        self.robot = robot
        self.n, self.m = robot.nv, robot.m
        self._check_terms = TermsCheck(
            self.n, self.m, robot.model.njoints - 1, "ContactObserver.update"
        )
        self.params = momentum_params(cfg, robot, dt)
        self.policy = policy if policy is not None else StreamPolicy()
        self._limits = sample_limits(robot, self.policy)
        self._in = SampleIntake(robot.nq, self.n, self.m)
        i = self._in  # the sample's check, compiled here (the first update may be live)
        self._plausible = entry_point(plausible, self._limits, i.q, i.v, i.tau, i.f, False)
        self.warn = True  # a broken declaration warns in one line (False: only reported)
        self.reset()
        # the compiled terms and step, bound to this instance's buffers (one per thread)
        self._rb = robot.compiled
        self._kin: Any = None
        if self._rb is not None:
            self._work = rigid_body.new_work(self._rb)
            self._terms = rigid_body.new_terms(self.n, self.m, robot.model.njoints - 1)
            i = self._in
            self._kin = entry_point(
                rigid_body.terms, self._rb, self._work, i.q, i.v, self._terms, True
            )
            self._step = entry_point(
                momentum_step,
                self.params,
                self.state,
                self._terms,
                0.0,
                0.0,
                i.v,
                i.tau,
                i.f,
                False,
            )

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()
    ) -> ContactObserver:
        """From a config file's ``robot``, ``observer`` (its declared uncertainty, its
        ``stream`` policy and period, as ``FaultObserver.from_config`` reads them) and
        ``momentum_observer`` sections (``key.path=value`` overrides applied first)."""
        s = load_sections(path, overrides)  # YAML only when a file is read
        observer = observer_alone(s.top, s.robot)
        sec = s.top.section("momentum_observer", required=False)
        cfg = parse_momentum(sec, s.robot, observer.uncertainty)
        if cfg is None:
            raise ConfigError(
                f"momentum_observer.enabled: false in {os.fspath(path)}, expected a config "
                "that runs the momentum observer"
            )
        return cls(s.robot, cfg, observer_period(s.top), observer.stream)

    def reset(self) -> None:
        """Forget everything: the next sample starts the observer afresh."""
        self.state = new_momentum_state(self.n, self.m, len(self.params.links))
        self._t: float | None = None  # the last valid sample's time [s]
        self._in.forget()
        self._valid, self._gap = True, False
        self._invalid_run, self._sensor_ok = 0, True
        self._warned: set[str] = set()
        self._exceeded = 0.0

    def acknowledge(self) -> None:
        """Clear the alarm and the sensor-health flag: the alarm latches again when the
        ratio next crosses 1, so a cause still present is flagged again. The evidence and
        the diagnosis are kept, since they follow the data (a sensor fault still present
        stays one, and stays accommodated); ``reset`` forgets them, for a sensor re-zeroed
        or replaced."""
        sc = self.state.scal
        sc[ALARM], sc[ALARM_TIME] = 0.0, math.nan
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
        if terms is not None:  # before the sample is taken: a refused call changes nothing
            terms = self._check_terms(terms)
        t = self._in.take(t, q, v, tau, f)
        q, v, f, tau_a = self._in.q, self._in.v, self._in.f, self._in.tau
        if tau is None:
            tau_a[:] = 0.0
        h = 0.0 if self._t is None else t - self._t
        self._gap = self._t is not None and h > self.policy.max_gap
        first = self._t is None or tau is None or self._gap
        self._valid = bool(self._plausible(self._limits, q, v, tau_a, f, tau is not None))
        if not self._valid:
            self._gap = False
            self._invalid_run += 1
            if self._invalid_run >= self.policy.invalid_limit:
                self._sensor_ok = False
            return self.estimate(t)
        if terms is None and self._kin is not None:
            if not self._kin(self._rb, self._work, q, v, self._terms, True):
                raise FdiError("update: the mass matrix is not positive definite at this state")
            self._step(
                self.params, self.state, self._terms, float(t), float(h), v, tau_a, f, bool(first)
            )
        else:
            T = terms if terms is not None else self.robot.terms(q, v, joints=True)
            momentum_step(self.params, self.state, T, t, h, v, tau_a, f, first)
        self._t = t
        self._invalid_run = 0
        self._warn()
        return self.estimate(t)

    def _warn(self) -> None:
        if not self.warn:
            return
        exceeded = committed_count(self.state.declarations.scal)
        if exceeded != self._exceeded:  # a breach since the last sample: warn once
            self._exceeded = exceeded
            d = self.state.declarations
            for line in new_warnings(self.params.declarations, d, self._warned):
                log.warning("fdi: %s", line)

    def declarations(self) -> dict[str, Any]:
        """Each declaration against the data so far (``declaration_report``)."""
        return declaration_report(self.params.declarations, self.state.declarations)

    def outcome(self) -> MomentumOutcome:
        """The diagnosis so far: first, final, every change, the contact's links."""
        return outcome(self.params, self.state, self.robot)

    def estimate(self, t: float | None = None) -> ContactEstimate:
        """The outputs of the last sample taken, stamped t [s] (default: its own time; NaN
        before any sample)."""
        S = self.state
        sc = S.scal
        # per sample: the first diagnosis from two scalars, the link only after a contact
        # (not the whole outcome with its list of changes)
        first, since = first_held(S)
        link, _ = contact_links(self.params, S, self.robot)
        alarm = sc[ALARM] != 0.0
        stamp = t if t is not None else (self._t if self._t is not None else math.nan)
        held = int(sc[HELD])
        return ContactEstimate(
            float(stamp),
            S.r.copy(),
            S.b.copy(),
            float(sc[RATIO]),
            bool(alarm),
            float(sc[ALARM_TIME]) if alarm else None,
            DIAGNOSES[int(sc[INSTANT])],
            DIAGNOSES[held],
            first,
            since,
            link,
            self._valid and int(sc[INSTANT]) == SENSOR_FAULT,
            sc[CONFIRMED] != 0.0,
            self._valid,
            self._gap,
            self._sensor_ok,
        )
