"""The PI fault observer of Section 4.2 (Eqs. 13, 16-18) as one compiled step.

Continuous model (13), with h(x) = [0; -M^-1 J^T]:

    xhat' = Lambda (x - xhat) + f(x, u) + h(x) (f_hat - w)
    w'    = Phi{ -Gamma h(x)^T D(x - xhat) } = Phi{ Gamma J M^-1 D_v(e) }

Discretisation (docs/paper.md, "Discrete time"): over one period the measured state is
taken as a first-order hold between samples and u, w and the model terms as a zero-order
hold at the start; the force reading as a zero- or first-order hold (``force_hold``). The
estimation error e = x - xhat then obeys exactly

    e_k = Phi e_{k-1} + Psi (s_k - c_k),   Phi = exp(-Lambda dt), Psi = Lambda^-1 (I - Phi),

where s_k is the state's mean rate over the period and c_k the model's prediction of it.
The integral of e over the period, from the same solution, drives w, which is then
projected onto U. ``observer_step`` is the one implementation: the streaming
``FaultObserver`` and both simulation engines call it.
"""

from __future__ import annotations

import numpy as np

from ..core.jit import kernel, subkernel
from ..core.linalg import matmul, norm2, solve
from ..model.rigid_body import RigidBody, RigidBodyWork, Terms, difference, terms
from .at_limit import at_joint_limit
from .pi_discrete import discrete_coefficients, sampled_bound
from .pi_params import (
    ACKED,
    ADAPTING,
    ALARM,
    AT_LIMIT,
    DEAD_ZONE,
    DET_TIME,
    HAS_ACC,
    HAS_PREV,
    INT_D,
    OVER,
    PHI,
    PHI_MIN,
    PSI,
    PSI_MIN,
    RAMP_K,
    RAMP_L,
    RESIDUAL,
    THRESHOLD,
    ObserverParams,
    ObserverState,
    resync_observer_state,
)
from .projection import project
from .samples import SampleLimits, plausible
from .thresholds import threshold_advance, threshold_value

__all__ = ["NOT_FINITE", "NOT_PD", "OK", "RELAX", "observer_step", "stream_step"]

# the fraction of the way to the dead zone's boundary an adaptation step takes when the whole
# step would pass it. 1 (straight onto it) makes a one-step correction whose loop gain is
# about -1.1 while w slides along the boundary: rounding then grows into a chatter of 1e-6 N
# (measured between the two engines); half the way damps it, and w converges as dt shrinks
RELAX = 0.5


@subkernel
def _outside_dead_zone(P: ObserverParams, S: ObserverState, alpha: float) -> bool:
    """Whether the residual after a fraction alpha of the adaptation step is outside the
    dead zone (the step's effect on e_v is S.step per unit of alpha)."""
    n = S.step.shape[0]
    for i in range(n):
        S.e_trial[i] = S.e[i]
        S.e_trial[n + i] = S.e[n + i] - alpha * S.step[i]
    r = norm2(S.e_trial)
    return r > threshold_value(P.dz_code, P.dz_p, S.eps_dz, S.direct, S.e_trial, r)


@subkernel
def _adapt(P: ObserverParams, S: ObserverState) -> None:
    """Eq. (17) over one period: w' = Gamma J M^-1 D_v(e), integrated exactly, with w's own
    ramp during the period fed back through e (the coupling of Eq. 19) and solved for,
    linearly implicitly, so the step stays accurate at large Gamma; then projected."""
    n = S.u.shape[0]
    m = S.w.shape[0]
    Minv, J, G, coef = S.Minv_prev, S.J_prev, P.gamma, S.coef
    JM, GJM, A = S.JM, S.GJM, S.A
    matmul(J, Minv, JM)
    matmul(G, JM, GJM)
    # A = I + GJM diag(ramp_K) JM^T (M^-1 J^T = JM^T, M^-1 being symmetric)
    for a in range(m):
        for b in range(m):
            s = 1.0 if a == b else 0.0
            for j in range(n):
                s += GJM[a, j] * coef[RAMP_K, n + j] * JM[b, j]
            A[a, b] = s
        r = 0.0
        for j in range(n):
            r += GJM[a, j] * S.int_e[j]
        S.rhs[a] = r
    if not solve(A, S.rhs, S.dw, S.solve_work):
        return  # singular coupling: skip this period's adaptation rather than divide by 0
    # the step moves e_v linearly: e_v(alpha) = e_v - alpha c, c = RAMP_L (JM^T dw). When
    # the whole step would take the residual inside the dead zone, take only part of the way
    # to the boundary (RELAX): the continuous law stops there, and a step past it would
    # overshoot the fault by a step's worth (docs/paper.md, "Stopping at the dead zone")
    for j in range(n):
        s = 0.0
        for k in range(m):
            s += JM[k, j] * S.dw[k]
        S.step[j] = coef[RAMP_L, n + j] * s
    alpha = 1.0
    if not _outside_dead_zone(P, S, 1.0):
        lo, hi = 0.0, 1.0  # outside at lo (the residual that made it adapt), inside at hi
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if _outside_dead_zone(P, S, mid):
                lo = mid
            else:
                hi = mid
        alpha = RELAX * hi
    for k in range(m):
        S.w_new[k] = S.w[k] + alpha * S.dw[k]
    project(P.proj_code, P.proj_p, S.w_new)
    for j in range(n):
        s = 0.0
        for k in range(m):
            s += JM[k, j] * (S.w_new[k] - S.w[k])
        S.e[n + j] -= coef[RAMP_L, n + j] * s
    for k in range(m):
        S.w[k] = S.w_new[k]


@kernel
def observer_step(
    P: ObserverParams,
    S: ObserverState,
    T: Terms,
    t: float,
    dt: float,
    q: np.ndarray,
    dq: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    f: np.ndarray,
    have_input: bool,
    may_adapt: bool = True,
) -> None:
    """One update at time t [s], the end of a period of dt [s].

    T: the model terms at the state measured now (kept for the next period); q (nq,): the
    configuration measured now; dq (n,): the tangent vector from the last sample's
    configuration to this one's; v (n,): measured velocity now; tau (n,): the torque applied
    over the period; f (m,): the force reading now. have_input: False on the first sample
    and after a re-synchronisation (nothing is integrated, only the state is taken).
    may_adapt: False while the contact diagnosis does not hold a sensor fault
    (``fdi.observers.momentum_kernel``): w is held, so that nothing is learned from a
    contact. A sample at a joint limit is held the same way and does not count toward the
    alarm (``fdi.observers.at_limit``). Results in S.out, S.w, S.scal, S.isolated.
    """
    n = v.shape[0]
    m = f.shape[0]
    e = S.e
    adapting = False
    held = at_joint_limit(P, S, t, q)
    if S.scal[HAS_PREV] != 0.0 and have_input:
        discrete_coefficients(P, S, dt)
        coef = S.coef
        # model prediction of the state rate over the period, Eq. (13) with w held:
        # u = tau - J^T (f_hat - w), acc = M^-1 (u - C v - g - F v)
        for i in range(n):
            s = tau[i]
            for k in range(m):
                fh = 0.5 * (S.f_prev[k] + f[k]) if P.first_order_force else S.f_prev[k]
                s -= S.J_prev[k, i] * (fh - S.w[k])
            S.u[i] = s
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += S.Minv_prev[i, j] * (S.u[j] - S.bias_prev[j])
            S.acc[i] = s
        for i in range(n):
            S.d[n + i] = (v[i] - S.v_prev[i]) / dt - S.acc[i]
            S.d[i] = dq[i] / dt - 0.5 * (S.v_prev[i] + v[i])
            S.u[i] -= S.fric_prev[i]  # what a mass error scales: tau - F v - J^T (f_hat - w)
        for i in range(n):
            S.int_e[i] = coef[PSI, n + i] * e[n + i] + coef[INT_D, n + i] * S.d[n + i]
        for i in range(2 * n):
            e[i] = coef[PHI, i] * e[i] + coef[PSI, i] * S.d[i]
        # thresholds (16): exact discrete filters of the bounds, held over the period
        if P.uses_bound:
            sampled_bound(P, S, dt)
        phi, psi = coef[PHI], coef[PSI]
        threshold_advance(
            P.dz_code, P.dz_p, S.eps_dz, S.eta, phi, psi, S.v_prev, S.scal[PHI_MIN], S.scal[PSI_MIN]
        )
        threshold_advance(
            P.det_code,
            P.det_p,
            S.eps_det,
            S.eta,
            phi,
            psi,
            S.v_prev,
            S.scal[PHI_MIN],
            S.scal[PSI_MIN],
        )
        for i in range(n):
            S.acc_prev[i] = S.acc[i]
        S.scal[HAS_ACC] = 1.0
        r = norm2(e)
        thr_dz = threshold_value(P.dz_code, P.dz_p, S.eps_dz, S.direct, e, r)
        thr_det = threshold_value(P.det_code, P.det_p, S.eps_det, S.direct, e, r)
        acked = S.scal[ACKED] != 0.0
        if S.scal[ALARM] == 0.0 and t >= P.detection_start and not held:
            # after an acknowledgement the residual sees only the part of a fault that w
            # does not explain: an estimate beyond the isolation level is a fault still
            # present, and detected again as one (docs/paper.md, the alarm policy)
            over = r > thr_det
            if acked:
                for k in range(m):
                    if abs(S.w[k]) > P.isolation:
                        over = True
            S.scal[OVER] = S.scal[OVER] + 1.0 if over else 0.0
            if S.scal[OVER] >= P.persistence:
                S.scal[ALARM] = 1.0
                S.scal[DET_TIME] = t
        # dead zone (18) and the optional gate on detection (Section 4.3), which stays open
        # once an alarm was acknowledged: the estimate keeps following the fault
        if may_adapt and not held and r > thr_dz and (not P.gated or S.scal[ALARM] != 0.0 or acked):
            _adapt(P, S)
            adapting = True
        if S.scal[ALARM] != 0.0:
            for k in range(m):
                if abs(S.w[k]) > P.isolation:
                    S.isolated[k] = 1.0
    else:
        r = norm2(e)
        thr_dz = threshold_value(P.dz_code, P.dz_p, S.eps_dz, S.direct, e, r)
        thr_det = threshold_value(P.det_code, P.det_p, S.eps_det, S.direct, e, r)
    # the model terms at this sample hold over the next period
    for i in range(n):
        S.v_prev[i] = v[i]
        S.bias_prev[i] = T.bias[i]
        S.fric_prev[i] = T.friction[i]
        for j in range(n):
            S.Minv_prev[i, j] = T.Minv[i, j]
    for k in range(m):
        S.f_prev[k] = f[k]
        for j in range(n):
            S.J_prev[k, j] = T.J[k, j]
    S.scal[HAS_PREV] = 1.0
    S.out[RESIDUAL] = r
    S.out[THRESHOLD] = thr_det
    S.out[DEAD_ZONE] = thr_dz
    S.out[ADAPTING] = 1.0 if adapting else 0.0
    S.out[AT_LIMIT] = 1.0 if held else 0.0


OK, NOT_FINITE, NOT_PD = 0, 1, 2  # what stream_step returns


@kernel
def stream_step(
    P: ObserverParams,
    S: ObserverState,
    rb: RigidBody,
    W: RigidBodyWork,
    T: Terms,
    L: SampleLimits,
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
    may_adapt: bool,
) -> int:
    """The sample at time t [s], dt [s] after the previous one; q_prev (nq,) is the previous
    sample's configuration, replaced by q on success; resync: the period was a gap, so the
    observer restarts from this sample (``resync_observer_state``); L: the limits of a
    valid sample. Returns OK; NOT_FINITE when a value of the sample (q, v, f, and tau when
    have_input) is NaN, inf or beyond L (``fdi.observers.samples.plausible``), and NOT_PD
    when the model's mass matrix is not positive definite at q: both leave every state
    untouched."""
    if not plausible(L, q, v, tau, f, have_input):
        return NOT_FINITE
    if not terms(rb, W, q, v, T, False):
        return NOT_PD
    if resync:
        resync_observer_state(S)
    if have_input:
        difference(rb, q_prev, q, dq)
    observer_step(P, S, T, t, dt, q, dq, v, tau, f, have_input, may_adapt)
    for i in range(q.shape[0]):
        q_prev[i] = q[i]
    return OK
