"""One sample of the streaming observer as one compiled call: the sample checked, the model
terms at it, the tangent from the last sample, and the observer's step.

A real loop calls this once per millisecond, so it is fused: one call into compiled code
per sample instead of three (each of which pays for unboxing its records). The maths is
``rigid_body.terms``, ``rigid_body.difference`` and ``observer_kernel.observer_step``, the
same the simulation engines run.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .observer_kernel import observer_step
from .observer_state import ObserverParams, ObserverState, resync_observer_state
from .rigid_body import RigidBody, RigidBodyWork, Terms, difference, terms

__all__ = ["NOT_FINITE", "NOT_PD", "OK", "stream_step"]

OK, NOT_FINITE, NOT_PD = 0, 1, 2  # what stream_step returns


@kernel
def _finite(x: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    return True


@kernel
def stream_step(
    P: ObserverParams,
    S: ObserverState,
    rb: RigidBody,
    W: RigidBodyWork,
    T: Terms,
    t: float,
    dt: float,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    f: np.ndarray,
    q_prev: np.ndarray,
    dq: np.ndarray,
    have_input: bool,
    resync: bool,
) -> int:
    """The sample at time t [s], dt [s] after the previous one; q_prev (nq,) is the previous
    sample's configuration, replaced by q on success; resync: the period was a gap, so the
    observer restarts from this sample (``resync_observer_state``). Returns OK; NOT_FINITE
    when a value of the sample (q, v, f, and tau when have_input) is NaN or inf, and NOT_PD
    when the model's mass matrix is not positive definite at q: both leave every state
    untouched."""
    if not (_finite(q) and _finite(v) and _finite(f)) or (have_input and not _finite(tau)):
        return NOT_FINITE
    if not terms(rb, W, q, v, T, False):
        return NOT_PD
    if resync:
        resync_observer_state(S)
    if have_input:
        difference(rb, q_prev, q, dq)
    observer_step(P, S, T, t, dt, dq, v, tau, f, have_input)
    for i in range(q.shape[0]):
        q_prev[i] = q[i]
    return OK
