"""``Diagnoser``: the whole diagnosis of one sample in one compiled call, for a real loop.

``update(t, q, v, tau, reading)`` takes the raw reading of the wrist sensor in its own
frame and sign, and returns the estimate, the alarm, the diagnosis (sensor fault or
contact, docs/contact.md), the declarations' check and the force the impedance
controller should use (the estimate subtracted once a sensor fault is confirmed, by the
config's ``accommodation`` policy). ``step`` takes the same sample, allocates nothing and
leaves its outputs in the diagnoser's arrays, for a loop that reads a few of them.

The observers it runs are a ``FaultObserver`` and a ``ContactObserver`` (``observer``,
``contact``), whose states the compiled call advances: their reports (``declarations``,
``outcome``, ``state_dict``) are theirs. docs/integrators.md is the guide.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..control.accommodation import (
    AccommodationConfig,
    accommodation_params,
    new_accommodation_state,
)
from ..core.errors import FdiError
from ..core.jit import entry_point
from ..model import rigid_body
from ..model.robot import Robot
from ..model.sensor import SensorConfig, SensorModel
from ..model.spec import load_sections
from ..observers.declarations import (
    DeclarationParams,
    DeclarationState,
    committed_count,
    new_warnings,
)
from ..observers.discrimination import NONE, SENSOR_FAULT
from ..observers.momentum_observer import ContactObserver
from ..observers.momentum_params import (
    DIAGNOSES,
    HELD,
    RATIO,
    MomentumConfig,
    MomentumOutcome,
    momentum_params,
    new_momentum_state,
    outcome,
    parse_momentum,
)
from ..observers.pi_config import observer_alone, observer_period
from ..observers.pi_kernel import NOT_FINITE, NOT_PD
from ..observers.pi_observer import FaultObserver
from ..observers.pi_params import (
    ADAPTING,
    ALARM,
    AT_LIMIT,
    DET_TIME,
    RESIDUAL,
    THRESHOLD,
    ObserverConfig,
)
from ..observers.samples import SampleIntake
from .step import ACCOMMODATED, NEW_BREACH, PipelineParams, PipelineState, pipeline_step

__all__ = ["Diagnoser", "DiagnoserOutput"]

log = logging.getLogger("fdi")


class DiagnoserOutput(NamedTuple):
    """The diagnosis at one sample.

    t [s]; f (m,) [N, N m]: the reading as a task force; residual, threshold: the PI
    observer's; alarm (latched until ``acknowledge``) and detection_time [s] or None;
    isolated (m,) bool; w (m,) [N]: the fault estimate; diagnosis: the momentum observer's
    held diagnosis now (``fdi.observers.momentum_params.DIAGNOSES``; 'sensor_fault' with
    every alarm when it is off); momentum_ratio; accommodated: the estimate was subtracted
    at this sample; corrected (m,): the force for the impedance filter, f less the
    estimate subtracted; corrected_feedforward (m,): the force for J^T f of Eq. (9);
    declarations_ok: every declaration held so far (force rate, F/T noise, velocity
    noise; ``declarations()`` has the numbers); valid, gap, sensor_ok, at_limit: as
    ``Estimate``.
    """

    t: float
    f: np.ndarray  # (m,)
    residual: float
    threshold: float
    alarm: bool
    detection_time: float | None
    isolated: np.ndarray  # (m,) bool
    w: np.ndarray  # (m,)
    adapting: bool
    diagnosis: str
    momentum_ratio: float
    accommodated: bool
    corrected: np.ndarray  # (m,)
    corrected_feedforward: np.ndarray  # (m,)
    declarations_ok: bool
    valid: bool = True
    gap: bool = False
    sensor_ok: bool = True
    at_limit: bool = False


class Diagnoser:
    """The sensor model, the momentum observer, the PI observer and the accommodation
    policy of one arm, stepped together. One instance per thread.

    momentum: None runs the paper's diagnosis alone (every alarm a sensor fault);
    accommodation: None is the paper's policy (after detection, both force terms
    corrected). dt: the nominal period [s] the momentum observer's hold is counted in.
    """

    def __init__(
        self,
        robot: Robot,
        observer: ObserverConfig,
        sensor: SensorConfig | None = None,
        momentum: MomentumConfig | None = None,
        accommodation: AccommodationConfig | None = None,
        dt: float = 1.0e-3,
    ) -> None:
        if robot.compiled is None:
            raise FdiError(
                f"Diagnoser: the compiled kernels do not handle the joints "
                f"{', '.join(robot.unsupported_joints)} of {robot.name}; use FaultObserver "
                "and ContactObserver, which fall back to Pinocchio"
            )
        self.robot = robot
        self.n, self.m, self.nq = robot.nv, robot.m, robot.nq
        self.sensor = SensorModel(robot, sensor or SensorConfig())
        self.observer = FaultObserver(robot, observer)
        self.contact = (
            None if momentum is None else ContactObserver(robot, momentum, dt, observer.stream)
        )
        acc = accommodation or AccommodationConfig("after_detection", True)
        self._policy = observer.stream
        self._max_gap = float(observer.stream.max_gap)
        self._in = SampleIntake(self.nq, self.n, len(self.sensor.columns), force="reading")
        rb = robot.compiled
        n, m = self.n, self.m
        mp = self.contact.params if self.contact else momentum_params(None, robot, dt)
        ms = self.contact.state if self.contact else new_momentum_state(n, m, 0)
        o = self.observer
        self.params = PipelineParams(
            rb,
            self.sensor.params,
            o._limits,
            mp,
            o.params,
            o.declaration_params,
            accommodation_params(acc, True),
        )
        self.state = PipelineState(
            rigid_body.new_work(rb),
            rigid_body.new_terms(n, m, robot.model.njoints - 1),
            ms,
            o.state,
            o.declaration_state,
            new_accommodation_state(m),
            np.zeros(self.nq),
            np.zeros(n),
            np.zeros(m),
            np.zeros(m),
            np.zeros(m),
            np.zeros(m),
            np.zeros(2),
        )
        i = self._in
        self._call = entry_point(
            pipeline_step, self.params, self.state, 0.0, 0.0, i.q, i.v, i.tau, i.f, False, False
        )
        self._warned: set[str] = set()
        self._clear_stream()

    @classmethod
    def from_config(cls, path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Diagnoser:
        """From a config file's ``robot``, ``observer``, ``sensor``, ``momentum_observer``
        and ``accommodation`` sections (``key.path=value`` overrides applied first), read
        as ``FaultObserver.from_config`` and ``ContactObserver.from_config`` read them."""
        s = load_sections(path, overrides)  # YAML only when a file is read
        observer = observer_alone(s.top, s.robot)
        sensor = SensorConfig.parse(s.top.section("sensor", required=False))
        momentum = parse_momentum(
            s.top.section("momentum_observer", required=False), s.robot, observer.uncertainty
        )
        accommodation = AccommodationConfig.parse(s.top.section("accommodation", required=False))
        return cls(s.robot, observer, sensor, momentum, accommodation, observer_period(s.top))

    # -- state --------------------------------------------------------------------------------
    def _clear_stream(self) -> None:
        self._t_prev = math.nan  # the last valid sample's time [s]
        self._in.forget()
        self._has_prev = False
        self._invalid_run = 0
        self._sensor_ok, self._valid, self._gap = True, True, False

    def reset(self) -> None:
        """Forget everything (a sensor re-zeroed or replaced): both observers restart."""
        self.observer.reset()
        if self.contact is not None:
            self.contact.reset()
        self.state = self.state._replace(
            momentum=self.contact.state if self.contact else self.state.momentum,
            observer=self.observer.state,
            declarations=self.observer.declaration_state,
        )
        self.state.accommodation[:] = 0.0
        self.state.flags[:] = 0.0
        self._warned = set()
        self._clear_stream()

    def acknowledge(self) -> None:
        """Clear both alarms and the sensor-health flag: a fault still present is detected
        again and stays accommodated (``FaultObserver.acknowledge``)."""
        self.observer.acknowledge()
        if self.contact is not None:
            self.contact.acknowledge()
        self._invalid_run, self._sensor_ok = 0, True

    # -- the step -----------------------------------------------------------------------------
    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None, reading: np.ndarray
    ) -> bool:
        """Take the sample at time t [s]: the state measured now, the torque that acted over
        the period that just ended (None on the first sample) and the sensor's reading now
        (``sensor.columns``). Returns whether it was valid; the outputs stay in ``w``,
        ``alarm``, ``corrected`` and ``output()``. A wrong shape, a non-numeric value or a
        time that does not increase is an FdiError naming it."""
        i = self._in
        t = i.check_time(t)
        # the caller's arrays as they are when of the kernels' type (it only reads them)
        q_a, v_a = i.own("q", q, i.q), i.own("v", v, i.v)
        f_a = i.own("reading", reading, i.f)
        if tau is None:
            i.tau[:] = 0.0
            tau_a = i.tau
        else:
            tau_a = i.own("tau", tau, i.tau)
        i.t_seen = t
        dt = t - self._t_prev if self._has_prev else 0.0
        self._gap = self._has_prev and dt > self._max_gap
        have_input = self._has_prev and tau is not None and not self._gap
        status = self._call(
            self.params, self.state, t, dt, q_a, v_a, tau_a, f_a, have_input, self._gap
        )
        if status == NOT_PD:
            raise FdiError("update: the mass matrix is not positive definite at this state")
        self._valid = status != NOT_FINITE
        if not self._valid:
            self._gap = False
            self._invalid_run += 1
            if self._invalid_run >= self._policy.invalid_limit:
                self._sensor_ok = False
            return False
        self._invalid_run = 0
        self._t_prev, self._has_prev = t, True
        if status == NEW_BREACH:  # a declaration broken since the last sample: warn once
            dp, d = self._declared()
            for line in new_warnings(dp, d, self._warned):
                log.warning("fdi: %s", line)
        return True

    def update(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None, reading: np.ndarray
    ) -> DiagnoserOutput:
        """``step``, then ``output()``."""
        self.step(t, q, v, tau, reading)
        return self.output()

    # -- outputs ------------------------------------------------------------------------------
    @property
    def w(self) -> np.ndarray:
        """The fault estimate (m,) [N] (a view, valid until the next step)."""
        return self.state.observer.w

    @property
    def alarm(self) -> bool:
        return bool(self.state.observer.scal[ALARM] != 0.0)

    @property
    def terms(self) -> rigid_body.Terms:
        """The model terms at the last valid sample's (q, v), for a controller on the same
        sample (``ImpedanceController.update(..., terms=)``): computed once for both."""
        return self.state.terms

    @property
    def corrected(self) -> np.ndarray:
        """The force for the impedance filter (m,) [N] (a view)."""
        return self.state.f_filter

    @property
    def diagnosis(self) -> str:
        """The held diagnosis now; without the momentum observer, 'sensor_fault' once the
        alarm latched."""
        if self.contact is None:
            return DIAGNOSES[SENSOR_FAULT] if self.alarm else DIAGNOSES[NONE]
        return DIAGNOSES[int(self.state.momentum.scal[HELD])]

    def output(self) -> DiagnoserOutput:
        """The outputs of the last sample taken (copies)."""
        S = self.state
        o = S.observer
        det = o.scal[DET_TIME]
        ok = committed_count(self._declared()[1].scal) == 0.0
        return DiagnoserOutput(
            self._in.t_seen,
            S.f.copy(),
            float(o.out[RESIDUAL]),
            float(o.out[THRESHOLD]),
            bool(o.scal[ALARM] != 0.0),
            None if det != det else float(det),
            o.isolated.astype(bool),
            o.w.copy(),
            bool(o.out[ADAPTING] != 0.0 and self._valid),
            self.diagnosis,
            float(S.momentum.scal[RATIO]) if self.contact else math.nan,
            bool(S.flags[ACCOMMODATED] != 0.0),
            S.f_filter.copy(),
            S.f_feedforward.copy(),
            bool(ok),
            self._valid,
            self._gap,
            self._sensor_ok,
            bool(o.out[AT_LIMIT] != 0.0 and self._valid),
        )

    def _declared(self) -> tuple[DeclarationParams, DeclarationState]:
        """The declarations' check that runs: the momentum observer's, else the PI
        observer's own (``pipeline_step`` keeps the one of the two)."""
        if self.contact is not None:
            return self.params.momentum.declarations, self.state.momentum.declarations
        return self.params.declarations, self.state.declarations

    def declarations(self) -> dict:
        """Each declaration against the data so far (``declaration_report``)."""
        if self.contact is not None:
            return self.contact.declarations()
        return self.observer.declarations()

    def outcome(self) -> MomentumOutcome | None:
        """The momentum observer's diagnosis so far (None when it is off)."""
        return (
            None
            if self.contact is None
            else outcome(self.contact.params, self.contact.state, self.robot)
        )
