"""The physical floor of the paper's loop: the same closed loop as fdi runs on the
Reyes & Kelly arm (its closed-form model of Section 5.1, the PI observer with the bound
dead zone and detection, the impedance controller, RK4 with Coulomb friction, the tanh
force and the bias), written out for n = m = 2 and compiled with numba. Its observer is
fdi's: the first-order force hold, the sampled-data bound with the person's force rate,
detection over the bound by a margin, and the adaptation step that stops short of the
dead zone (docs/paper.md), so its final estimate matches the engine's.

It is a measuring device for ``benchmarks/engine.py``, not part of fdi: what a
hand-written 2-DOF loop costs per step on this machine, to set the generic engine against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

A1, A2, A3, G1, G2, L = 2.3516, 0.0838, 0.1019, 38.466, 1.827, 0.45  # Section 5.1
F = (2.288, 0.175)


@njit(cache=True, fastmath=False)
def _model(q, v, out):
    """M (3 entries), M^-1 (3), bias (2), p (2), J (4), Jdot v (2), closed form."""
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    m11, m12, m22 = A1 + 2 * A2 * c2, A3 + A2 * c2, A3
    det = m11 * m22 - m12 * m12
    out[0], out[1], out[2] = m11, m12, m22
    out[3], out[4], out[5] = m22 / det, -m12 / det, m11 / det
    out[6] = -2 * A2 * s2 * v[0] * v[1] - A2 * s2 * v[1] ** 2 + G1 * s1 + G2 * s12 + F[0] * v[0]
    out[7] = A2 * s2 * v[0] ** 2 + G2 * s12 + F[1] * v[1]
    out[8], out[9] = L * (s1 + s12), -L * (c1 + c12)
    out[10], out[11], out[12], out[13] = L * (c1 + c12), L * c12, L * (s1 + s12), L * s12
    w12 = v[0] + v[1]
    out[14] = L * (-s1 * v[0] ** 2 - s12 * w12**2)
    out[15] = L * (c1 * v[0] ** 2 + c12 * w12**2)


@njit(cache=True, fastmath=False)
def _acc(q, v, tau, f, fc, vc, m, a):
    _model(q, v, m)
    t0 = tau[0] - (m[10] * f[0] + m[12] * f[1]) - m[6]
    t1 = tau[1] - (m[11] * f[0] + m[13] * f[1]) - m[7]
    for i in range(2):
        s = math.tanh(v[i] / vc)
        c = (0.5 * (fc[i, 0] + fc[i, 1]) + 0.5 * (fc[i, 0] - fc[i, 1]) * s) * s
        if i == 0:
            t0 -= c
        else:
            t1 -= c
    a[0] = m[3] * t0 + m[4] * t1
    a[1] = m[4] * t0 + m[5] * t1


@njit(cache=True, fastmath=False)
def observer_period(
    t,
    dt,
    q,
    v,
    qp,
    vp,
    taup,
    fm0,
    fm1,
    fp,
    mp,
    w,
    e,
    eps,
    acc_prev,
    has_acc,
    coef,
    gamma,
    tau_bar,
    f_rate,
    margin,
    alarm,
):
    """The observer over the period that ended at t (model terms of its start: mp; coef
    rows phi, psi, intd, rl, rk at dt); returns the alarm time (-1 while none)."""
    phi, psi, intd, rl, rk = coef[0], coef[1], coef[2], coef[3], coef[4]
    fh0, fh1 = 0.5 * (fp[0] + fm0), 0.5 * (fp[1] + fm1)  # first-order hold
    u0 = taup[0] - (mp[10] * (fh0 - w[0]) + mp[12] * (fh1 - w[1]))
    u1 = taup[1] - (mp[11] * (fh0 - w[0]) + mp[13] * (fh1 - w[1]))
    ac0 = mp[3] * (u0 - mp[6]) + mp[4] * (u1 - mp[7])
    ac1 = mp[4] * (u0 - mp[6]) + mp[5] * (u1 - mp[7])
    dv0, dv1 = (v[0] - vp[0]) / dt - ac0, (v[1] - vp[1]) / dt - ac1
    dq0 = (q[0] - qp[0]) / dt - 0.5 * (vp[0] + v[0])
    dq1 = (q[1] - qp[1]) / dt - 0.5 * (vp[1] + v[1])
    ie0, ie1 = psi[2] * e[2] + intd[2] * dv0, psi[3] * e[3] + intd[3] * dv1
    e[0], e[1] = phi[0] * e[0] + psi[0] * dq0, phi[1] * e[1] + psi[1] * dq1
    e[2], e[3] = phi[2] * e[2] + psi[2] * dv0, phi[3] * e[3] + psi[3] * dv1
    # the sampled-data bound: friction through |M^-1|, the force's rate through
    # |M^-1 J^T|, the model acceleration's change, and the chord on the position part
    un0 = abs(mp[3]) * tau_bar[0] + abs(mp[4]) * tau_bar[1]
    un1 = abs(mp[4]) * tau_bar[0] + abs(mp[5]) * tau_bar[1]
    ra0 = (
        (abs(mp[3] * mp[10] + mp[4] * mp[11]) + abs(mp[3] * mp[12] + mp[4] * mp[13])) * f_rate * dt
    )
    ra1 = (
        (abs(mp[4] * mp[10] + mp[5] * mp[11]) + abs(mp[4] * mp[12] + mp[5] * mp[13])) * f_rate * dt
    )
    da0 = abs(ac0 - acc_prev[0]) if has_acc else 0.0
    da1 = abs(ac1 - acc_prev[1]) if has_acc else 0.0
    acc_prev[0], acc_prev[1] = ac0, ac1
    eps[0] = phi[0] * eps[0] + psi[0] * dt * (2.0 * un0 + ra0 + da0) / 8.0
    eps[1] = phi[1] * eps[1] + psi[1] * dt * (2.0 * un1 + ra1 + da1) / 8.0
    eps[2] = phi[2] * eps[2] + psi[2] * (un0 + 0.25 * ra0 + 0.5 * da0)
    eps[3] = phi[3] * eps[3] + psi[3] * (un1 + 0.25 * ra1 + 0.5 * da1)
    r = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2 + e[3] ** 2)
    bound = math.sqrt(eps[0] ** 2 + eps[1] ** 2 + eps[2] ** 2 + eps[3] ** 2)
    if alarm < 0 and r > (1.0 + margin) * bound:
        alarm = t
    if alarm >= 0 and r > bound:
        # JM = J M^-1 (J = [[m10, m11], [m12, m13]], M^-1 = [[m3, m4], [m4, m5]])
        jm00 = mp[10] * mp[3] + mp[11] * mp[4]
        jm01 = mp[10] * mp[4] + mp[11] * mp[5]
        jm10 = mp[12] * mp[3] + mp[13] * mp[4]
        jm11 = mp[12] * mp[4] + mp[13] * mp[5]
        g00, g01 = gamma[0] * jm00, gamma[0] * jm01
        g10, g11 = gamma[1] * jm10, gamma[1] * jm11
        b00 = 1 + g00 * rk[2] * jm00 + g01 * rk[3] * jm01
        b01 = g00 * rk[2] * jm10 + g01 * rk[3] * jm11
        b10 = g10 * rk[2] * jm00 + g11 * rk[3] * jm01
        b11 = 1 + g10 * rk[2] * jm10 + g11 * rk[3] * jm11
        r0, r1 = g00 * ie0 + g01 * ie1, g10 * ie0 + g11 * ie1
        det = b00 * b11 - b01 * b10
        dw0, dw1 = (b11 * r0 - b01 * r1) / det, (b00 * r1 - b10 * r0) / det
        # a step that would end inside the dead zone goes half way to its boundary
        s0 = rl[2] * (jm00 * dw0 + jm10 * dw1)
        s1 = rl[3] * (jm01 * dw0 + jm11 * dw1)
        alpha = 1.0
        if math.sqrt(e[0] ** 2 + e[1] ** 2 + (e[2] - s0) ** 2 + (e[3] - s1) ** 2) <= bound:
            lo, hi = 0.0, 1.0
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                rm = e[0] ** 2 + e[1] ** 2 + (e[2] - mid * s0) ** 2 + (e[3] - mid * s1) ** 2
                if math.sqrt(rm) > bound:
                    lo = mid
                else:
                    hi = mid
            alpha = 0.5 * hi
        nw0 = min(max(w[0] + alpha * dw0, -50.0), 50.0)
        nw1 = min(max(w[1] + alpha * dw1, -50.0), 50.0)
        e[2] -= rl[2] * (jm00 * (nw0 - w[0]) + jm10 * (nw1 - w[1]))
        e[3] -= rl[3] * (jm01 * (nw0 - w[0]) + jm11 * (nw1 - w[1]))
        w[0], w[1] = nw0, nw1
    return alarm


@njit(cache=True, fastmath=False)
def coefficients(lam, dt, coef):
    """The observer's discrete coefficients at period dt, rows as observer_period reads them."""
    for i in range(4):
        ph = math.exp(-lam[i] * dt)
        ps = (1.0 - ph) / lam[i]
        coef[0, i], coef[1, i] = ph, ps
        coef[2, i] = (dt - ps) / lam[i]
        coef[3, i] = (dt - ps) / (lam[i] * dt)
        coef[4, i] = (0.5 * dt * dt - (dt - ps) / lam[i]) / (lam[i] * dt)


@njit(cache=True, fastmath=False)
def run_floor(
    steps, dt, q0, lam, gamma, tau_bar, f_rate, margin, Ad, Bz, Aacc, Mdinv, Kp, Kv, fc, onset, bias
):
    """One run of the closed loop; returns the final w (2,) and the alarm time."""
    q, v = q0.copy(), np.zeros(2)
    m = np.zeros(16)
    mp = np.zeros(16)
    e = np.zeros(4)
    eps = np.zeros(4)
    w = np.zeros(2)
    z = np.zeros(4)
    qp, vp = q.copy(), v.copy()
    taup, fp = np.zeros(2), np.zeros(2)
    acc_prev = np.zeros(2)
    coef = np.zeros((5, 4))
    coefficients(lam, dt, coef)
    p0 = np.zeros(2)
    alarm = -1.0
    a1, a2, a3, a4 = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
    f = np.zeros(2)
    tau = np.zeros(2)
    zn = np.zeros(4)
    qs, vs2, vs3, vs4 = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
    for k in range(steps):
        t = k * dt
        _model(q, v, m)
        if k == 0:
            p0[0], p0[1] = m[8], m[9]
        ft = 30.0 * math.tanh(0.2 * t)
        fm0 = ft + (bias[0] if t >= onset else 0.0)
        fm1 = ft + (bias[1] if t >= onset else 0.0)
        if k > 0:  # the observer over the period that ended (terms of its start: mp)
            alarm = observer_period(
                t,
                dt,
                q,
                v,
                qp,
                vp,
                taup,
                fm0,
                fm1,
                fp,
                mp,
                w,
                e,
                eps,
                acc_prev,
                k > 1,
                coef,
                gamma,
                tau_bar,
                f_rate,
                margin,
                alarm,
            )
        # the controller, with accommodation after the alarm
        fc0 = fm0 - (w[0] if alarm >= 0 else 0.0)
        fc1 = fm1 - (w[1] if alarm >= 0 else 0.0)
        xi0, xi1 = p0[0] - m[8] - z[0], p0[1] - m[9] - z[1]
        dx0 = -(m[10] * v[0] + m[11] * v[1]) - z[2]
        dx1 = -(m[12] * v[0] + m[13] * v[1]) - z[3]
        ax0 = -(Aacc[0, 0] * z[0] + Aacc[0, 1] * z[1] + Aacc[0, 2] * z[2] + Aacc[0, 3] * z[3])
        ax1 = -(Aacc[1, 0] * z[0] + Aacc[1, 1] * z[1] + Aacc[1, 2] * z[2] + Aacc[1, 3] * z[3])
        ax0 += -Mdinv * fc0 + Mdinv * (Kp * xi0 + Kv * dx0) - m[14]
        ax1 += -Mdinv * fc1 + Mdinv * (Kp * xi1 + Kv * dx1) - m[15]
        det = m[10] * m[13] - m[11] * m[12]
        qd0, qd1 = (m[13] * ax0 - m[11] * ax1) / det, (m[10] * ax1 - m[12] * ax0) / det
        tau[0] = m[0] * qd0 + m[1] * qd1 + m[10] * fc0 + m[12] * fc1 + m[6]
        tau[1] = m[1] * qd0 + m[2] * qd1 + m[11] * fc0 + m[13] * fc1 + m[7]
        for i in range(4):
            zn[i] = (
                Ad[i, 0] * z[0]
                + Ad[i, 1] * z[1]
                + Ad[i, 2] * z[2]
                + Ad[i, 3] * z[3]
                + Bz[i, 0] * fc0
                + Bz[i, 1] * fc1
            )
        for i in range(4):
            z[i] = zn[i]
        for i in range(16):
            mp[i] = m[i]
        for i in range(2):
            qp[i], vp[i], taup[i] = q[i], v[i], tau[i]
        fp[0], fp[1] = fm0, fm1
        # the plant: RK4 over the period, the person's force along
        f[0] = f[1] = ft
        h = dt
        _acc(q, v, tau, f, fc, 0.01, m, a1)
        for i in range(2):
            qs[i], vs2[i] = q[i] + 0.5 * h * v[i], v[i] + 0.5 * h * a1[i]
        _acc(qs, vs2, tau, f, fc, 0.01, m, a2)
        for i in range(2):
            qs[i], vs3[i] = q[i] + 0.5 * h * vs2[i], v[i] + 0.5 * h * a2[i]
        _acc(qs, vs3, tau, f, fc, 0.01, m, a3)
        for i in range(2):
            qs[i], vs4[i] = q[i] + h * vs3[i], v[i] + h * a3[i]
        _acc(qs, vs4, tau, f, fc, 0.01, m, a4)
        for i in range(2):
            q[i] += h / 6 * (v[i] + 2 * vs2[i] + 2 * vs3[i] + vs4[i])
            v[i] += h / 6 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i])
    return w, alarm


# the streaming floor's state, one flat array: m [0:16], mp [16:32], e [32:36], eps [36:40],
# w [40:42], qp [42:44], vp [44:46], fp [48:50], acc_prev [50:52], and scal [52:57]: has_prev,
# has_acc, the alarm time, t_prev, the period the coefficients are for
STATE_SIZE = 57


def new_stream_state() -> np.ndarray:
    st = np.zeros(STATE_SIZE)
    st[54] = -1.0  # no alarm
    return st


@njit(cache=True, fastmath=False)
def stream_update(t, q, v, tau, f, st, coef, lam, gamma, tau_bar, f_rate, margin):
    """One sample of the closed-form observer, as a loop would call it from Python: what
    ``FaultObserver.update`` does for this arm, written out (no records, no checks beyond
    finiteness). tau: the torque over the period that ended at t, as ``update`` takes it.
    Returns the alarm time (-1 while none)."""
    m, mp, e, eps, w = st[0:16], st[16:32], st[32:36], st[36:40], st[40:42]
    qp, vp, fp, acc_prev, scal = (
        st[42:44],
        st[44:46],
        st[48:50],
        st[50:52],
        st[52:57],
    )
    for x in (q[0], q[1], v[0], v[1], tau[0], tau[1], f[0], f[1]):
        if not math.isfinite(x):
            return scal[2]
    _model(q, v, m)
    if scal[0] != 0.0:
        dt = t - scal[3]
        if dt != scal[4]:
            coefficients(lam, dt, coef)
            scal[4] = dt
        scal[2] = observer_period(
            t,
            dt,
            q,
            v,
            qp,
            vp,
            tau,
            f[0],
            f[1],
            fp,
            mp,
            w,
            e,
            eps,
            acc_prev,
            scal[1] != 0.0,
            coef,
            gamma,
            tau_bar,
            f_rate,
            margin,
            scal[2],
        )
        scal[1] = 1.0
    for i in range(16):
        mp[i] = m[i]
    for i in range(2):
        qp[i], vp[i], fp[i] = q[i], v[i], f[i]
    scal[0], scal[3] = 1.0, t
    return scal[2]
