"""The generalized-momentum observer's step (``fdi.observers.momentum_params`` holds its
method, records and state), one compiled call per sample, run inside the control loop
and behind ``ContactObserver``.

The diagnosis rests on positive evidence from the reading (docs/contact.md, "The rule"):
a jump of the reading, faster than the declared force rate and noise allow, is a
*candidate*. A real force at the tool leaves the residual where it was (the torques agree
with the reading); a bias Delta of the reading moves it to J^T Delta through the filter.
The candidate is judged for ``candidate_samples``: accepted as a bias (the *anchor*) when
the residual follows the bias' prediction and leaves the real force's, dropped otherwise.
``sensor_fault`` holds while the anchor explains the whole residual; a residual the anchor
does not explain is tested against the hypotheses (``fdi.observers.discrimination``):
``ambiguous`` when the wrist's span explains it (a drift, an undecided jump), ``contact``
when it does not. A change of the instant diagnosis is held once it lasted ``hold``.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import kernel, subkernel
from ..model.rigid_body import Terms
from .declarations import count_jump, declaration_step, excuse_jump
from .discrimination import AMBIGUOUS, CONTACT, NONE, SENSOR_FAULT, hypotheses
from .momentum_params import (
    ALARM,
    ALARM_TIME,
    CAND_AGE,
    CONFIRMED,
    FELT_CALM,
    FELT_MOVING,
    FIRST_CODE,
    FIRST_TIME,
    FLOOR,
    HAS_ANCHOR,
    HAS_CAND,
    HELD,
    INSTANT,
    MAX_CHANGES,
    N_CHANGES,
    OVER_COUNT,
    QUIET,
    RATIO,
    STARTED,
    STREAK_CODE,
    STREAK_LEN,
    STREAK_START,
    MomentumParams,
    MomentumState,
)

__all__ = ["momentum_step"]


@kernel
def momentum_step(
    P: MomentumParams,
    S: MomentumState,
    T: Terms,
    t: float,
    h: float,
    v: np.ndarray,
    tau_prev: np.ndarray,
    f: np.ndarray,
    first: bool,
) -> None:
    """Take the sample at t [s] after a period h [s]: T the model terms at the measured
    state, v (n,) the measured velocity, tau_prev (n,) the torque held over the period,
    f (m,) the sensor's reading. first: the observer (re)starts on this sample (its
    filters restart; the anchor, the diagnosis and the declarations' record are kept)."""
    n, m = v.shape[0], f.shape[0]
    M, J, sc = T.M, T.J, S.scal
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * v[j]
        S.p[i] = s
        S.beta[i] = T.g[i] + T.friction[i] - T.Ctv[i]
        s = 0.0
        for k in range(m):
            s += J[k, i] * f[k]
        S.jtf[i] = s
    # the model acceleration over the period, M^-1 (tau - J^T f - (C v + g + F v)) with the
    # torque and the force held over it, for the declarations
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += T.Minv[i, j] * (tau_prev[j] - S.jtf_prev[j] - T.bias[j])
        S.acc[i] = s
    restart = first or sc[STARTED] == 0.0
    event = sc[RATIO] > 1.0
    jump = declaration_step(P.declarations, S.declarations, t, h, f, v, S.acc, event, restart)
    if restart:
        _restart(P, S, T)
    else:
        _filters(P, S, T, h, tau_prev, f, jump)
        _judge(P, S)
        code = _instant(P, S, T, t, v)
        _hold(P, S, t, code)
        if code == SENSOR_FAULT and sc[HELD] == SENSOR_FAULT:
            sc[CONFIRMED] = 1.0
    for i in range(n):
        S.p_prev[i] = S.p[i]
        S.beta_prev[i] = S.beta[i]
        S.jtf_prev[i] = S.jtf[i]
    for k in range(m):
        S.f_prev[k] = f[k]


@subkernel
def _restart(P: MomentumParams, S: MomentumState, T: Terms) -> None:
    """The filters start from this sample: the residual at zero, its bound at the part of
    the uncertainty known without a period, the anchor's prediction anew, no candidate."""
    for i in range(S.r.shape[0]):
        S.r[i] = 0.0
        S.bf[i] = P.torque_bound[i] + P.mass_error * (abs(T.g[i]) + abs(T.Ctv[i]))
        S.b[i] = S.bf[i]
        S.trap[i] = 0.0
        S.pred_a[i] = S.unc_a[i] = S.pred_c[i] = S.unc_c[i] = 0.0
    S.scal[STARTED] = 1.0
    S.scal[HAS_CAND] = 0.0


@subkernel
def _filters(
    P: MomentumParams,
    S: MomentumState,
    T: Terms,
    h: float,
    tau_prev: np.ndarray,
    f: np.ndarray,
    jump: bool,
) -> None:
    """Advance the residual r, its bound b, a jump's sampling error and the predictions of
    the anchor and of the candidate, all through the same filter, a = 1 - exp(-K h)."""
    n, m = S.r.shape[0], f.shape[0]
    M, J, sc = T.M, T.J, S.scal
    a = 1.0 - math.exp(-P.gain * h)
    if jump:
        if sc[HAS_CAND] == 0.0:
            for k in range(m):
                S.delta_c[k] = 0.0
                S.ud_c[k] = 0.0
            for i in range(n):
                S.pred_c[i] = S.unc_c[i] = 0.0
        sc[HAS_CAND], sc[CAND_AGE] = 1.0, 0.0
        for k in range(m):
            S.delta_c[k] += f[k] - S.f_prev[k]
            # the jump as measured: two noisy readings and one period of the true force
            S.ud_c[k] += 2.0 * P.force_noise[k] + P.force_rate[k] * h
    for i in range(n):
        dp = S.p[i] - S.p_prev[i]
        e = dp / h - tau_prev[i] + 0.5 * (S.beta[i] + S.beta_prev[i])
        e += 0.5 * (S.jtf[i] + S.jtf_prev[i])
        eps = P.torque_bound[i] + P.mass_error * (abs(dp) / h + abs(T.g[i]) + abs(T.Ctv[i]))
        step = 0.0
        c_in, c_unc, a_in, a_unc = 0.0, 0.0, 0.0, 0.0
        for k in range(m):
            jk = J[k, i]
            # the person's force changing within the period, and the reading's noise through
            # the trapezoid of J^T f
            eps += abs(jk) * (P.force_rate[k] * 0.5 * h + P.force_noise[k])
            a_in += jk * S.delta_a[k]
            a_unc += abs(jk) * S.ud_a[k]
            if sc[HAS_CAND] != 0.0:
                d = S.delta_c[k]
                if jump:  # a bias seen at the period's end enters its trapezoid by half
                    d -= 0.5 * (f[k] - S.f_prev[k])
                c_in += jk * d
                c_unc += abs(jk) * S.ud_c[k]
            if jump:
                step += abs(jk * (f[k] - S.f_prev[k]))
        # a noise of amplitude sigma on v enters F v, and p = M v; the filter of its
        # differences telescopes: at most 2 a |M_i.| sigma / h on r, not through b's filter
        # (its effect on C^T v is of second order, left to the margin)
        eps += P.damping[i] * P.velocity_noise[i]
        noise = 0.0
        for j in range(n):
            noise += 2.0 * a * abs(M[i, j]) * P.velocity_noise[j] / h
        S.r[i] += a * (e - S.r[i])
        S.bf[i] += a * (eps - S.bf[i])
        S.b[i] = S.bf[i] + noise
        # a force that steps within the period is in the trapezoid by anything from 0 to
        # all of it: half of its torque is the sampling error, which then decays
        S.trap[i] = (1.0 - a) * S.trap[i] + a * 0.5 * step
        S.pred_a[i] += a * (a_in - S.pred_a[i])
        S.unc_a[i] += a * (a_unc - S.unc_a[i])
        if sc[HAS_CAND] != 0.0:
            S.pred_c[i] += a * (c_in - S.pred_c[i])
            S.unc_c[i] += a * (c_unc - S.unc_c[i])


@subkernel
def _judge(P: MomentumParams, S: MomentumState) -> None:
    """Judge the candidate jump: a bias when the residual follows its prediction and has
    left the real force's (where the anchor alone puts it), a real force when it does not
    follow; undecided after ``candidate_samples``, dropped (never a sensor fault)."""
    sc = S.scal
    if sc[HAS_CAND] == 0.0:
        return
    real_ok, bias_ok = True, True
    for i in range(S.r.shape[0]):
        room = (1.0 + P.margin) * S.b[i] + FLOOR + S.unc_a[i] + S.trap[i]
        base = S.r[i] - S.pred_a[i]
        if abs(base) > room:
            real_ok = False
        if abs(base - S.pred_c[i]) > room + S.unc_c[i]:
            bias_ok = False
    if bias_ok and not real_ok:
        for k in range(S.delta_a.shape[0]):
            S.delta_a[k] += S.delta_c[k]
            S.ud_a[k] += S.ud_c[k]
        for i in range(S.r.shape[0]):
            S.pred_a[i] += S.pred_c[i]
            S.unc_a[i] += S.unc_c[i]
        sc[HAS_ANCHOR], sc[HAS_CAND] = 1.0, 0.0
        excuse_jump(S.declarations)
        # an anchor zero within its own uncertainty is the bias undone (a re-tare)
        gone = True
        for k in range(S.delta_a.shape[0]):
            if abs(S.delta_a[k]) > S.ud_a[k]:
                gone = False
        if gone:
            _forget_anchor(S)
    elif not bias_ok:  # a real force, faster than declared
        sc[HAS_CAND] = 0.0
        count_jump(S.declarations)
    else:
        sc[CAND_AGE] += 1.0
        if sc[CAND_AGE] >= P.candidate_samples:
            sc[HAS_CAND] = 0.0
            count_jump(S.declarations)


@subkernel
def _forget_anchor(S: MomentumState) -> None:
    for k in range(S.delta_a.shape[0]):
        S.delta_a[k] = S.ud_a[k] = 0.0
    for i in range(S.r.shape[0]):
        S.pred_a[i] = S.unc_a[i] = 0.0
    S.scal[HAS_ANCHOR] = S.scal[CONFIRMED] = 0.0


@subkernel
def _instant(P: MomentumParams, S: MomentumState, T: Terms, t: float, v: np.ndarray) -> int:
    """This sample's diagnosis: what the anchor leaves of the residual, against the
    hypotheses when it is over its tolerance; the episode's link statistics."""
    n, sc = S.r.shape[0], S.scal
    explained = True
    ratio = 0.0
    for i in range(n):
        room = (1.0 + P.margin) * S.b[i] + FLOOR + S.trap[i]
        ratio = max(ratio, abs(S.r[i]) / room)
        S.tol[i] = room + S.unc_a[i]
        S.base[i] = S.r[i] - S.pred_a[i]
        if abs(S.base[i]) > S.tol[i]:
            explained = False
    sc[RATIO] = ratio
    if ratio > 1.0 and sc[ALARM] == 0.0:
        sc[ALARM], sc[ALARM_TIME] = 1.0, t
    if explained:
        if sc[QUIET] == 0.0:  # a quiet stretch begins
            for i in range(n):
                S.calm_run[i] = S.calm_tol_run[i] = 0.0
        for i in range(n):
            S.calm_run[i] = max(S.calm_run[i], abs(S.base[i]))
            S.calm_tol_run[i] = max(S.calm_tol_run[i], S.tol[i])
        sc[QUIET] += 1.0
        return SENSOR_FAULT if sc[HAS_ANCHOR] != 0.0 else NONE
    if sc[QUIET] >= P.hold:  # a new episode: its statistics start afresh
        sc[OVER_COUNT] = 0.0
        for li in range(S.consistent.shape[0]):
            S.consistent[li] = 0.0
        for i in range(n):
            S.felt[i] = 0.0
            S.calm[i] = S.calm_run[i]
            S.calm_tol[i] = S.calm_tol_run[i]
    sc[QUIET] = 0.0
    sensor = hypotheses(S.work, S.base, S.tol, 0.0, T.J, T.Jj, P.links)
    sc[OVER_COUNT] += 1.0
    for li in range(S.consistent.shape[0]):
        if S.work.misfit[li] <= 1.0:
            S.consistent[li] += 1.0
    for i in range(n):
        # the joint feels the push when its residual stands out of what it was before, by
        # more than the bound has grown since (the motion's own uncertainty), never asking
        # more than the bound: a finer test than the bound, for naming the link only. A
        # joint that moves at all may carry any friction the bound declares: there, the bound
        grown = max(0.0, S.tol[i] - S.calm_tol[i])
        level = FELT_CALM * S.calm[i] + grown + FLOOR
        if abs(v[i]) >= FELT_MOVING or level > S.tol[i]:
            level = S.tol[i]
        if abs(S.base[i]) > level:
            S.felt[i] += 1.0
    return AMBIGUOUS if sensor else CONTACT


@subkernel
def _hold(P: MomentumParams, S: MomentumState, t: float, code: int) -> None:
    """Hold a change of the diagnosis once the new one lasted ``hold`` samples, and record
    it (its time: when it began)."""
    sc = S.scal
    sc[INSTANT] = float(code)
    if code == sc[STREAK_CODE]:
        sc[STREAK_LEN] += 1.0
    else:
        sc[STREAK_CODE], sc[STREAK_START], sc[STREAK_LEN] = float(code), t, 1.0
    if sc[STREAK_LEN] >= P.hold and code != sc[HELD]:
        sc[HELD] = float(code)
        c = int(sc[N_CHANGES])
        if c < MAX_CHANGES:
            S.changes[c, 0] = sc[STREAK_START]
            S.changes[c, 1] = float(code)
        sc[N_CHANGES] = c + 1.0
        if sc[FIRST_CODE] == NONE and code != NONE:
            sc[FIRST_CODE], sc[FIRST_TIME] = float(code), sc[STREAK_START]
