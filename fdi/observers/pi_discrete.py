"""The PI observer in discrete time: the exact coefficients of its error filter at one
period, and the drive of the sampled-data bound (docs/paper.md, "Discrete time" and "The
sampled-data bound"). ``fdi.observers.pi_kernel`` steps the observer with them.
"""

from __future__ import annotations

import math

from ..core.jit import subkernel
from .pi_params import (
    DT_COEF,
    HAS_ACC,
    INT_D,
    PHI,
    PHI_MIN,
    PSI,
    PSI_MIN,
    RAMP_K,
    RAMP_L,
    ObserverParams,
    ObserverState,
)

__all__ = ["discrete_coefficients", "sampled_bound"]


@subkernel
def discrete_coefficients(P: ObserverParams, S: ObserverState, dt: float) -> None:
    """The discrete coefficients at period dt, recomputed only when dt changes."""
    if S.scal[DT_COEF] == dt:
        return
    lam, coef = P.lam, S.coef
    n2 = lam.shape[0]
    lam_min = lam[0]
    for i in range(n2):
        li = lam[i]
        lam_min = min(lam_min, li)
        ph = math.exp(-li * dt)
        ps = (1.0 - ph) / li
        coef[PHI, i] = ph
        coef[PSI, i] = ps
        # integral over the period of e(t) = Phi(t) e0 + Psi(t) d: Psi e0 + Lambda^-1 (dt - Psi) d
        coef[INT_D, i] = (dt - ps) / li
        # a linear ramp of w over the period, dw t / dt, moves e_v by -L (M^-1 J^T dw) at the
        # period's end and its integral by -K (M^-1 J^T dw); exact, per component
        coef[RAMP_L, i] = (dt - ps) / (li * dt)
        coef[RAMP_K, i] = (0.5 * dt * dt - (dt - ps) / li) / (li * dt)
    S.scal[PHI_MIN] = math.exp(-lam_min * dt)
    S.scal[PSI_MIN] = (1.0 - S.scal[PHI_MIN]) / lam_min
    S.scal[DT_COEF] = dt


@subkernel
def sampled_bound(P: ObserverParams, S: ObserverState, dt: float) -> None:
    """The sampled-data bound's drive (2n,), per component of e and in state units, and its
    direct part (docs/paper.md, "The sampled-data bound"):

    eta_v = u_v + |M^-1 J^T| f_rate dt c + |change of the model acceleration| / 2, with
            u_v = |M^-1| (tau_bar + F v_noise) + |M^-1 J^T| f_bar + delta' |M^-1 u| what the
            model does not know, c = 1/4 for the first-order force hold, 1/2 for the
            zero-order one, and the last term the state's motion within the period;
    eta_q = v_noise + dt D / 8, D = 2 u_v + |M^-1 J^T| f_rate dt + |change of the model
            acceleration|: the measured velocity in q's rate, and the chord the first-order
            hold of q draws through a velocity whose slope varies by D within the period;
    direct_v = 2 (Psi_v / dt) v_noise, the velocity noise that reaches e_v unfiltered.
    """
    n = S.u.shape[0]
    m = S.w.shape[0]
    Minv, J, eta = S.Minv_prev, S.J_prev, S.eta
    hold = 0.25 if P.first_order_force else 0.5
    psi = S.coef[PSI]
    has_acc = S.scal[HAS_ACC] != 0.0
    for i in range(n):
        # the state's motion within the period: the model acceleration is held while the
        # true one moves; its change over the last period estimates that to first order
        da = abs(S.acc[i] - S.acc_prev[i]) if has_acc else 0.0
        s_tau = 0.0
        s_u = 0.0
        for j in range(n):
            s_tau += abs(Minv[i, j]) * (P.tau_bar[j] + P.damping[j] * P.v_noise[j])
            s_u += Minv[i, j] * S.u[j]
        unknown = s_tau + P.model_gain * abs(s_u)
        rate = 0.0
        for k in range(m):
            mjt = 0.0  # (M^-1 J^T)[i, k]
            for j in range(n):
                mjt += Minv[i, j] * J[k, j]
            unknown += abs(mjt) * P.f_bar[k]
            rate += abs(mjt) * P.f_rate[k] * dt
        eta[n + i] = unknown + hold * rate + 0.5 * da
        eta[i] = P.v_noise[i] + dt * (2.0 * unknown + rate + da) / 8.0
        S.direct[i] = 0.0
        S.direct[n + i] = 2.0 * psi[n + i] / dt * P.v_noise[i]
