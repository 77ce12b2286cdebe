"""The generalized-momentum observer's step (``fdi.observers.momentum_params`` holds its
method, records and state), one compiled call per sample, run inside the control loop
and behind ``ContactObserver``."""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import kernel
from ..model.rigid_body import Terms
from .discrimination import CONTACT, NONE, SENSOR_FAULT, discriminate
from .momentum_params import (
    ALARM,
    ALARM_TIME,
    INSTANT,
    LATCH_LINK,
    LATCH_TIME,
    LATCHED,
    RATIO,
    STARTED,
    STREAK_CODE,
    STREAK_LEN,
    STREAK_LINK,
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
    f (m,) the sensor's reading."""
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
    if first or sc[STARTED] == 0.0:
        for i in range(n):
            S.r[i] = 0.0
            S.bf[i] = P.torque_bound[i] + P.mass_error * (abs(T.g[i]) + abs(T.Ctv[i]))
            S.b[i] = S.bf[i]
        sc[STARTED] = 1.0
    else:
        a = 1.0 - math.exp(-P.gain * h)
        ratio = 0.0
        for i in range(n):
            dp = S.p[i] - S.p_prev[i]
            e = dp / h - tau_prev[i] + 0.5 * (S.beta[i] + S.beta_prev[i])
            e += 0.5 * (S.jtf[i] + S.jtf_prev[i])
            eps = P.torque_bound[i] + P.mass_error * (abs(dp) / h + abs(T.g[i]) + abs(T.Ctv[i]))
            for k in range(m):
                eps += abs(J[k, i]) * P.force_rate[k] * 0.5 * h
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
            lim = (1.0 + P.margin) * S.b[i]
            if lim > 0.0:
                ratio = max(ratio, abs(S.r[i]) / lim)
            elif S.r[i] != 0.0:  # nothing declared on this joint, yet a residual
                ratio = math.inf
        sc[RATIO] = ratio
        if ratio > 1.0 and sc[ALARM] == 0.0:
            sc[ALARM], sc[ALARM_TIME] = 1.0, t
        code, link = NONE, -1
        if ratio > 1.0:
            code, link = discriminate(S.work, S.r, S.b, P.margin, J, T.Jj, P.links)
        sc[INSTANT] = float(code)
        if code == sc[STREAK_CODE] and (code != CONTACT or link == sc[STREAK_LINK]):
            sc[STREAK_LEN] += 1.0
        else:
            sc[STREAK_CODE], sc[STREAK_START], sc[STREAK_LINK] = float(code), t, float(link)
            sc[STREAK_LEN] = 1.0
        definite = code == SENSOR_FAULT or code == CONTACT
        if sc[LATCHED] == 0.0 and definite and sc[STREAK_LEN] >= P.hold:
            sc[LATCHED], sc[LATCH_TIME], sc[LATCH_LINK] = float(code), sc[STREAK_START], link
    for i in range(n):
        S.p_prev[i] = S.p[i]
        S.beta_prev[i] = S.beta[i]
        S.jtf_prev[i] = S.jtf[i]
