"""The one compiled call of ``fdi.Diagnoser``: a raw sample in, every output of the
diagnosis in its buffers.

It composes the kernels the simulator and the streaming observers run, in the order of the
simulator's ``control_step``: the model terms once (with the joint Jacobians the momentum
observer needs), the sensor's reading to the task force (``sensor_wrench``), the momentum
observer, the PI observer (learning only from samples a sensor fault explains), then the
accommodation policy. No maths of its own: ``tests/test_diagnoser.py`` checks it against
the separate observers, bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..control.accommodation import AccommodationParams, accommodate
from ..core.jit import kernel, subkernel
from ..model.rigid_body import RigidBody, RigidBodyWork, Terms, difference, terms
from ..model.sensor import SensorParams, sensor_wrench
from ..observers.declarations import (
    DeclarationParams,
    DeclarationState,
    count_jump,
    declaration_step,
    exceeded_count,
)
from ..observers.discrimination import SENSOR_FAULT
from ..observers.momentum_kernel import momentum_step
from ..observers.momentum_params import CONFIRMED, INSTANT, MomentumParams, MomentumState
from ..observers.pi_kernel import NOT_FINITE, NOT_PD, OK, observer_step
from ..observers.pi_params import (
    ALARM,
    RESIDUAL,
    THRESHOLD,
    ObserverParams,
    ObserverState,
    resync_observer_state,
)
from ..observers.samples import SampleLimits, plausible

__all__ = ["ACCOMMODATED", "NEW_BREACH", "PipelineParams", "PipelineState", "pipeline_step"]

# PipelineState.flags: the estimate was subtracted at this sample; the samples committed
# against the declarations at the last one (``exceeded_count``)
ACCOMMODATED, EXCEEDED = 0, 1
NEW_BREACH = 3  # what pipeline_step returns when a declaration broke at this sample


class PipelineParams(NamedTuple):
    """Everything fixed about one diagnosis."""

    rb: RigidBody
    sensor: SensorParams
    limits: SampleLimits
    momentum: MomentumParams  # ``enabled`` False: the paper's diagnosis alone
    observer: ObserverParams
    declarations: DeclarationParams  # checked here only without the momentum observer
    accommodation: AccommodationParams


class PipelineState(NamedTuple):
    """What the call reads and writes; the observers' states are those of the
    ``FaultObserver`` and ``ContactObserver`` the ``Diagnoser`` holds."""

    work: RigidBodyWork
    terms: Terms
    momentum: MomentumState
    observer: ObserverState
    declarations: DeclarationState
    accommodation: np.ndarray  # the policy's state (``new_accommodation_state``)
    q_prev: np.ndarray  # (nq,) the last valid sample's configuration
    dq: np.ndarray  # (n,) the tangent from it to this one
    f: np.ndarray  # (m,) [N, N m] the task force of this sample
    f_filter: np.ndarray  # (m,) the force for the impedance filter (f - used)
    f_feedforward: np.ndarray  # (m,) the force for J^T f of Eq. (9)
    used: np.ndarray  # (m,) the estimate subtracted (zero when none)
    flags: np.ndarray  # (2,) ACCOMMODATED, EXCEEDED


@subkernel
def _finite(x: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not abs(x[i]) < np.inf:  # NaN fails too
            return False
    return True


@kernel
def pipeline_step(
    P: PipelineParams,
    S: PipelineState,
    t: float,
    dt: float,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    reading: np.ndarray,
    have_input: bool,
    resync: bool,
) -> int:
    """The sample at t [s], dt [s] after the last valid one: q (nq,), v (n,), tau (n,) the
    torque over the period that ended (read when have_input), reading: the sensor's, in
    its frame and sign. resync: the period was a gap (the observers restart their filters
    on this sample). Returns OK, or NOT_FINITE (a value not finite or implausible) or
    NOT_PD (M not positive definite at q), which leave the observers untouched."""
    if not (_finite(q) and _finite(v) and _finite(reading)):
        return NOT_FINITE
    if have_input and not _finite(tau):
        return NOT_FINITE
    T, W = S.terms, S.work
    if not terms(P.rb, W, q, v, T, True):
        return NOT_PD
    j = P.sensor.joint
    sensor_wrench(P.sensor, W.oR[j], W.op[j], T.pos, reading, S.f)
    f = S.f
    if not plausible(P.limits, q, v, tau, f, have_input):
        return NOT_FINITE
    if resync:
        resync_observer_state(S.observer)
    if have_input:
        difference(P.rb, S.q_prev, q, S.dq)
    # the momentum observer first: the estimate learns only from a sample that a sensor
    # fault explains, and only a confirmed sensor fault is accommodated
    may_adapt, allowed = True, True
    if P.momentum.enabled:
        momentum_step(P.momentum, S.momentum, T, t, dt, v, tau, f, not have_input)
        may_adapt = S.momentum.scal[INSTANT] == SENSOR_FAULT
        allowed = S.momentum.scal[CONFIRMED] != 0.0
    obs = S.observer
    observer_step(P.observer, obs, T, t, dt, q, S.dq, v, tau, f, have_input, may_adapt)
    if not P.momentum.enabled:
        event = obs.out[RESIDUAL] > obs.out[THRESHOLD]
        D = S.declarations
        declaration_step(P.declarations, D, t, dt, f, v, obs.acc, event, not have_input)
        count_jump(D)  # alone, no observer judges a jump of the reading
    on = accommodate(
        P.accommodation,
        S.accommodation,
        t,
        obs.scal[ALARM] != 0.0,
        obs.w,
        f,
        S.f_filter,
        S.f_feedforward,
        S.used,
        allowed,
    )
    S.flags[ACCOMMODATED] = 1.0 if on else 0.0
    for i in range(q.shape[0]):
        S.q_prev[i] = q[i]
    sc = S.momentum.declarations.scal if P.momentum.enabled else S.declarations.scal
    exceeded = exceeded_count(sc)
    if exceeded != S.flags[EXCEEDED]:
        S.flags[EXCEEDED] = exceeded
        return NEW_BREACH
    return OK
