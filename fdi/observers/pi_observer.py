"""The PI fault observer for a streaming loop: a replay of logged data or a real 1 kHz loop.

``FaultObserver`` is the paper's PI observer (Section 4.2) behind the streaming interface
(``fdi.observers.interface.Observer``: ``update(t, q, v, tau, f)`` once per sample, with
the caller's own timestamp); its maths
is the one compiled step ``fdi.observers.pi_kernel.observer_step``, the same the simulation
engines run. What a real sensor adds is handled here: irregular periods (the discrete
formulas use each actual period), gaps (re-synchronisation), non-finite samples (skipped
and flagged, a run of them lowers the sensor-health flag), timestamps that do not increase
(refused), and a saved and restored state. docs/integrators.md is the integrator's guide.
"""

from __future__ import annotations

import copy
import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import FdiError
from ..core.jit import entry_point
from ..model import rigid_body
from ..model.robot import Robot, Terms
from ..model.spec import load_sections
from ..model.terms_check import TermsCheck
from .declarations import (
    DEFAULT_MARGIN,
    declaration_params,
    declaration_report,
    declare_alone,
    new_declaration_state,
    new_warnings,
)
from .estimates import Estimate
from .pi_config import observer_alone
from .pi_kernel import NOT_FINITE, NOT_PD, observer_step, stream_step
from .pi_params import (
    ACKED,
    ADAPTING,
    ALARM,
    AT_LIMIT,
    DEAD_ZONE,
    DET_TIME,
    DT_COEF,
    LIMIT_T,
    OVER,
    RESIDUAL,
    THRESHOLD,
    ObserverConfig,
    new_observer_state,
    observer_params,
    reset_observer_state,
    resync_observer_state,
)
from .samples import SampleIntake, plausible, sample_limits
from .saved_state import check_state, fingerprint, read_state

__all__ = ["FaultObserver"]

log = logging.getLogger("fdi")


# the stream's own scalars in a saved state: (t_prev, t_seen, has_prev, invalid_run, sensor_ok)
_STREAM_FIELDS = 5


class FaultObserver:
    """The PI observer (Eqs. 13, 16-18): detection, isolation and identification of an
    additive force-sensor fault. Build it from a robot and an observer config (or from a
    config file with ``from_config``): nothing about simulation is needed.

    ``update`` returns an ``Estimate``; ``step`` takes the same sample and returns only
    whether it was valid, leaving the outputs in the observer (``w``, ``alarm``,
    ``estimate()``): a loop that reads a few of them allocates less. One instance keeps
    one model-evaluation buffer: use one per thread.
    """

    def __init__(self, robot: Robot, cfg: ObserverConfig) -> None:
        n, m = robot.nv, robot.m
        if cfg.Lambda.shape != (2 * n,) or cfg.Gamma.shape != (m, m):
            raise FdiError(
                f"observer gains: Lambda {cfg.Lambda.shape} and Gamma {cfg.Gamma.shape} do not "
                f"fit n={n}, m={m}; expected ({2 * n},) and ({m}, {m})"
            )
        for name, a in (("Lambda", cfg.Lambda), ("Gamma", cfg.Gamma)):
            if not np.all(np.isfinite(a)):
                raise FdiError(f"observer gains: {name} holds {a.tolist()}, expected finite")
        if np.any(cfg.Lambda <= 0):
            raise FdiError(f"observer gains: Lambda = {cfg.Lambda.tolist()}, expected > 0 [1/s]")
        self.robot, self.cfg = robot, cfg
        self.n, self.m, self.nq = n, m, robot.nq
        self.params = observer_params(cfg, n, m, robot.damping, robot.limits)
        self.state = new_observer_state(n, m)
        self._max_gap = float(cfg.stream.max_gap)
        self._invalid_limit = int(cfg.stream.invalid_limit)
        self._limits = sample_limits(robot, cfg.stream)
        self._new_intake(SampleIntake(self.nq, n, m))
        self._q_prev = np.zeros(self.nq)
        self._dq = np.zeros(n)
        self._rb = robot.compiled
        self._check_terms = TermsCheck(n, m, None, "FaultObserver.update")
        u = cfg.uncertainty
        self.declaration_params = declaration_params(
            u.force_rate, u.force_bound, u.velocity_noise, float(u.mass_error), DEFAULT_MARGIN
        )
        # a ContactObserver beside it checks the declarations too, and tells a fault's onset
        # from a force faster than declared: then this one need not (fdi.diagnose)
        self.check_declarations = True
        self._new_declarations()
        self._new_buffers()
        self._clear_stream()

    def _new_declarations(self) -> None:
        self.declaration_state = new_declaration_state(self.n, self.m)
        self._warned: set[str] = set()
        self._exceeded = 0.0

    def _new_intake(self, intake: SampleIntake) -> None:
        # the sample is copied into these, so the compiled step always sees one array type
        self._in = intake
        self._q, self._v, self._tau, self._f = intake.q, intake.v, intake.tau, intake.f

    def _new_buffers(self) -> None:
        """The model-evaluation scratch and the compiled step, bound to this instance."""
        self._step: Callable[..., int] | None = None
        if self._rb is not None:
            self._work = rigid_body.new_work(self._rb)
            self._terms = rigid_body.new_terms(self.n, self.m)
            self._step = entry_point(stream_step, *self._step_args(0.0, 0.0, False))
            # the step with a caller's terms (a controller's, of the same types), compiled
            # here too, not at the first update, which may be inside a live loop
            entry_point(observer_step, *self._observer_args(self._terms, 0.0, 0.0, False, False))
            entry_point(resync_observer_state, self.state)
        self._declare = entry_point(declare_alone, *self._declare_args(0.0, 0.0, False))
        self._plausible = entry_point(
            plausible, self._limits, self._q, self._v, self._tau, self._f, False
        )

    def _declare_args(self, t: float, dt: float, first: bool) -> tuple[object, ...]:
        s = self.state
        event = bool(s.out[RESIDUAL] > s.out[THRESHOLD])
        return (
            self.declaration_params,
            self.declaration_state,
            t,
            dt,
            self._f,
            self._v,
            s.acc,
            event,
            first,
        )

    def _step_args(
        self, t: float, dt: float, have_input: bool, resync: bool = False, may_adapt: bool = True
    ) -> tuple[object, ...]:
        return (
            self.params,
            self.state,
            self._rb,
            self._work,
            self._terms,
            self._limits,
            t,
            dt,
            self._q,
            self._v,
            self._tau,
            self._f,
            self._q_prev,
            self._dq,
            have_input,
            resync,
            may_adapt,
        )

    def _clear_stream(self) -> None:
        self._t_prev = math.nan  # the last valid sample's time [s]
        self._in.forget()
        self._has_prev = False
        self._invalid_run = 0
        self._sensor_ok = True
        self._valid = True
        self._gap = False

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()
    ) -> FaultObserver:
        """From a config file's ``robot`` and ``observer`` sections (``key.path=value``
        overrides applied first); designed gains are designed as
        ``fdi.observers.pi_config.observer_alone`` says."""
        s = load_sections(path, overrides)  # YAML only when a file is read
        return cls(s.robot, observer_alone(s.top, s.robot))

    # -- state --------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: the next update restarts with xhat = x and w = 0."""
        reset_observer_state(self.state)
        self._new_declarations()
        self._clear_stream()

    def acknowledge(self) -> None:
        """Clear the alarm, the isolation flags and the sensor-health flag, keeping the
        estimate w: the detector re-arms, and a fault still present is detected again.

        Once acknowledged, the estimate keeps adapting with the gate open, and an estimate
        beyond ``isolation`` is itself a detection (``persistence`` samples in a row): the
        residual no longer sees the part of the fault that w explains. A sensor re-zeroed
        or replaced is a ``reset``."""
        s = self.state.scal
        if s[ALARM] != 0.0:  # acknowledging no alarm changes nothing
            s[ACKED] = 1.0
        s[ALARM], s[OVER], s[DET_TIME] = 0.0, 0.0, math.nan
        self.state.isolated[:] = 0.0
        self._invalid_run = 0
        self._sensor_ok = True

    def copy(self) -> FaultObserver:
        """An independent observer in the same state (it shares only robot and config)."""
        new = copy.copy(self)
        new.state = type(self.state)(*(a.copy() for a in self.state))
        d = self.declaration_state
        new.declaration_state = type(d)(*(a.copy() for a in d))
        new._warned = set(self._warned)
        new._new_intake(copy.deepcopy(self._in))
        for name in ("_q_prev", "_dq"):
            setattr(new, name, getattr(self, name).copy())
        new._new_buffers()
        return new

    def state_dict(self) -> dict[str, np.ndarray]:
        """The observer's whole state as named arrays (copies), for ``load_state_dict``
        after a controller restart; ``save_state`` writes it to a file."""
        out = {f"state.{k}": np.array(a) for k, a in self.state._asdict().items()}
        out["q_prev"] = self._q_prev.copy()
        out["stream"] = np.array(
            [self._t_prev, self._in.t_seen, self._has_prev, self._invalid_run, self._sensor_ok],
            dtype=float,
        )
        out["fingerprint"] = fingerprint(self.robot.name, (self.nq, self.n, self.m), self.params)
        return out

    def load_state_dict(self, saved: Mapping[str, np.ndarray]) -> None:
        """Restore a state from ``state_dict`` of an observer of the same arm and config;
        a state of another observer, or one holding impossible values, is refused."""
        # NaN until filled: the detection time, the period of the coefficients, the times
        # of the last samples before the first one
        check_state(
            saved,
            self.state_dict(),
            {"state.scal": (DET_TIME, DT_COEF, LIMIT_T), "stream": (0, 1)},
        )
        t_prev, t_seen, has_prev, invalid_run, sensor_ok = (float(x) for x in saved["stream"])
        flags_ok = has_prev in (0.0, 1.0) and sensor_ok in (0.0, 1.0)
        if not flags_ok or invalid_run < 0 or invalid_run != int(invalid_run):
            raise FdiError(f"load_state_dict: stream holds {saved['stream'].tolist()}, not flags")
        for k, a in self.state._asdict().items():
            a[...] = saved[f"state.{k}"]
        self._q_prev[:] = saved["q_prev"]
        self._t_prev, self._in.t_seen = t_prev, t_seen
        self._has_prev, self._sensor_ok = bool(has_prev), bool(sensor_ok)
        self._invalid_run = int(invalid_run)

    def save_state(self, path: str | os.PathLike[str]) -> Path:
        """Write ``state_dict`` to an .npz file, atomically."""
        from ..io.atomic import write_npz

        return write_npz(Path(path), self.state_dict())

    def load_state(self, path: str | os.PathLike[str]) -> None:
        """Restore a state written by ``save_state`` (``fdi.observers.saved_state``)."""
        self.load_state_dict(read_state(path, self.state_dict()))

    @property
    def w(self) -> np.ndarray:
        """The fault estimate (m,) [N] (a copy)."""
        return self.state.w.copy()

    @property
    def alarm(self) -> bool:
        return bool(self.state.scal[ALARM])

    @property
    def detection_time(self) -> float | None:
        d = float(self.state.scal[DET_TIME])
        return None if math.isnan(d) else d

    @property
    def sensor_ok(self) -> bool:
        """False once ``stream.invalid_limit`` samples in a row were invalid."""
        return self._sensor_ok

    # -- the step -----------------------------------------------------------------------------
    def step(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
        may_adapt: bool = True,
    ) -> bool:
        """Take a sample as ``update`` does; returns whether it was valid (finite and
        plausible, ``fdi.observers.samples``)."""
        if terms is not None:  # before the sample is taken: a refused call changes nothing
            terms = self._check_terms(terms)
        t = self._in.take(t, q, v, tau, f)
        dt = t - self._t_prev if self._has_prev else 0.0
        self._gap = self._has_prev and dt > self._max_gap
        have_input = self._has_prev and tau is not None and not self._gap
        if self._step is not None and terms is None:
            status = self._step(*self._step_args(t, dt, have_input, self._gap, may_adapt))
        else:
            status = self._python_step(t, dt, have_input, self._gap, terms, may_adapt)
        if status == NOT_PD:
            raise FdiError("update: the mass matrix is not positive definite at this state")
        self._valid = status != NOT_FINITE
        if not self._valid:
            self._gap = False
            self._invalid_run += 1
            if self._invalid_run >= self._invalid_limit:
                self._sensor_ok = False
            return False
        self._invalid_run = 0
        if self.check_declarations:
            # alone, no observer judges a jump of the reading: each counts at once
            exceeded = self._declare(*self._declare_args(t, dt, not have_input))
            if exceeded != self._exceeded:  # a breach since the last sample: warn once
                self._exceeded = exceeded
                d = self.declaration_state
                for line in new_warnings(self.declaration_params, d, self._warned):
                    log.warning("fdi: %s", line)
        self._t_prev = t
        self._has_prev = True
        return True

    def declarations(self) -> dict[str, Any]:
        """Each declaration of the observer's uncertainty against the data so far
        (``fdi.observers.declarations.declaration_report``); a restored state starts this
        record afresh."""
        return declaration_report(self.declaration_params, self.declaration_state)

    def _python_step(
        self,
        t: float,
        dt: float,
        have_input: bool,
        resync: bool,
        terms: Terms | None,
        may_adapt: bool,
    ) -> int:
        """``stream_step`` for an arm the compiled kernels do not support, or when the
        caller brings the model terms."""
        if not self._plausible(self._limits, self._q, self._v, self._tau, self._f, have_input):
            return NOT_FINITE
        if resync:
            resync_observer_state(self.state)
        if terms is None:
            terms = self.robot.terms(self._q, self._v)
        if have_input:
            self._dq[:] = self.robot.difference(self._q_prev, self._q)
        observer_step(*self._observer_args(terms, t, dt, have_input, may_adapt))
        self._q_prev[:] = self._q
        return 0

    def _observer_args(
        self, terms: Terms, t: float, dt: float, have_input: bool, may_adapt: bool
    ) -> tuple[object, ...]:
        return (
            self.params, self.state, terms, t, dt, self._q, self._dq, self._v, self._tau,
            self._f, have_input, may_adapt,
        )  # fmt: skip

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
        may_adapt: bool = True,
    ) -> Estimate:
        """Take the sample at time t [s]: the state measured now, the torque that acted over
        the period that just ended (None on the first sample) and the force reading now.

        terms: ``robot.terms(q, v)`` if the caller already has it (a controller does).
        A sample with a NaN or inf is skipped and returned with ``valid=False``; t must
        increase from sample to sample (an FdiError otherwise), and a wrong shape or a
        non-numeric value is an FdiError naming the argument. may_adapt: False holds the
        estimate w on this sample (pass a ``ContactObserver``'s ``may_adapt``, so that a
        contact is never learned as a bias).
        """
        self.step(t, q, v, tau, f, terms, may_adapt)
        return self.estimate()

    def estimate(self) -> Estimate:
        """The outputs of the last sample taken."""
        s = self.state
        out = s.out.tolist()
        det = s.scal[DET_TIME]
        return Estimate(
            self._in.t_seen,
            out[RESIDUAL],
            out[THRESHOLD],
            out[DEAD_ZONE],
            bool(s.scal[ALARM] != 0.0),
            None if det != det else float(det),  # NaN until the alarm latches
            s.isolated.astype(bool),
            s.w.copy(),
            out[ADAPTING] != 0.0 and self._valid,
            self._valid,
            self._gap,
            self._sensor_ok,
            bool(out[AT_LIMIT] != 0.0 and self._valid),
        )
