"""The PI fault observer of Section 4.2 (Eqs. 13, 16-18), in discrete time.

Continuous model (13), with h(x) = [0; -M^-1 J^T]:

    xhat' = Lambda (x - xhat) + f(x, u) + h(x) (f_hat - w)
    w'    = Phi{ -Gamma h(x)^T D(x - xhat) } = Phi{ Gamma J M^-1 D_v(e) }

Discretisation (docs/paper.md, "Discrete time"): over one period the measured state is
taken as a first-order hold between samples and u, f_hat, w and the model terms as a
zero-order hold at the start. The estimation error e = x - xhat then obeys exactly

    e_k = Phi e_{k-1} + Psi (s_k - c_k),   Phi = exp(-Lambda dt), Psi = Lambda^-1 (I - Phi),

where s_k is the state's mean rate over the period ((q_k - q_{k-1}) / dt on the joint
manifold, (v_k - v_{k-1}) / dt) and c_k the model's prediction of it. This is exact for the
linear part at any Lambda dt (the paper's Lambda dt reaches 0.45). The integral of e over
the period, from the same solution, drives w, which is then projected onto U.

``update`` takes the new measured state and the torque and force that acted during the
period that just ended, so it needs nothing from the future and fits a 1 kHz loop.
"""

from __future__ import annotations

import copy
import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import lapack

from .config import ObserverConfig, ThresholdConfig
from .errors import ConfigError
from .robot import Robot, Terms

__all__ = ["Estimate", "FaultObserver"]


class Estimate(NamedTuple):
    """The observer's outputs at one sample.

    residual: ||e_x||; threshold: detection threshold; dead_zone: the dead-zone threshold
    epsilon(t) of Eq. (18); alarm: latched; detection_time [s] or None; isolated: per task
    axis, latched once |w_i| exceeded the isolation level after the alarm; w (m,) [N]: the
    fault estimate; adapting: whether w moved this sample.
    """

    t: float
    residual: float
    threshold: float
    dead_zone: float
    alarm: bool
    detection_time: float | None
    isolated: np.ndarray  # (m,) bool
    w: np.ndarray  # (m,) [N]
    adapting: bool


class FaultObserver:
    """Detection, isolation and identification of an additive force-sensor fault."""

    def __init__(self, robot: Robot, cfg: ObserverConfig, dt: float) -> None:
        n, m = robot.nv, robot.m
        if cfg.Lambda.shape != (2 * n,) or cfg.Gamma.shape != (m, m):
            raise ConfigError(
                f"observer gains: Lambda {cfg.Lambda.shape} and Gamma {cfg.Gamma.shape} do not "
                f"fit n={n}, m={m}; expected ({2 * n},) and ({m}, {m})"
            )
        self.robot, self.cfg, self.dt = robot, cfg, dt
        self.n, self.m = n, m
        lam = np.asarray(cfg.Lambda, dtype=float)
        phi = np.exp(-lam * dt)
        psi = (1.0 - phi) / lam
        self._phi_q, self._phi_v = phi[:n], phi[n:]
        self._psi_q, self._psi_v = psi[:n], psi[n:]
        # integral over the period of e(t) = Phi(t) e0 + Psi(t) d: Psi e0 + Lambda^-1 (dt - Psi) d
        self._int_d = (dt - psi[n:]) / lam[n:]
        # a linear ramp of w over the period, Delta w t / dt, moves e_v by -L (M^-1 J^T Delta w)
        # at the period's end and its integral by -K (M^-1 J^T Delta w); exact, per component
        lv, pv = lam[n:], psi[n:]
        self._ramp_L = (dt - pv) / (lv * dt)
        self._ramp_K = (0.5 * dt * dt - (dt - pv) / lv) / (lv * dt)
        self._eye_m = np.eye(m)
        lam_min = float(lam.min())
        self._phi_min = float(np.exp(-lam_min * dt))
        self._psi_min = (1.0 - self._phi_min) / lam_min
        self._Gamma = np.asarray(cfg.Gamma, dtype=float)
        self._f_bar = np.asarray(cfg.force_bound, dtype=float)
        delta = cfg.mass_error
        self._model_gain = delta / (1.0 - delta)  # |1/s - 1| for s in [1 - delta, 1 + delta]
        self._tau_bar_scaled = np.asarray(cfg.torque_bound, dtype=float) / (1.0 - delta)
        self._has_f_bar = bool(self._f_bar.any())
        self._uses_bound = "bound" in (cfg.dead_zone.kind, cfg.detection.kind)
        self._share_eps = cfg.dead_zone.kind == cfg.detection.kind == "bound"
        self._same_bound = self._share_eps and (
            (cfg.dead_zone.floor, cfg.dead_zone.componentwise)
            == (cfg.detection.floor, cfg.detection.componentwise)
        )
        kinds = {cfg.dead_zone.kind: cfg.dead_zone, cfg.detection.kind: cfg.detection}
        self._paper = kinds.get("paper")  # Eq. (27)'s settings, when either uses it
        self._ungated = cfg.gate == "none"
        self._inv_dt = 1.0 / dt
        self._euclidean = robot.euclidean
        self.reset()

    # -- state -----------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: the next update restarts with xhat = x and w = 0."""
        n, m = self.n, self.m
        self.t = -self.dt
        self.w = np.zeros(m)
        self.e_q = np.zeros(n)
        self.e_v = np.zeros(n)
        # per-component bounds of |e_v| (kind 'bound'); |e_q| has none: q' = v is exact
        self.eps_dz = np.zeros(n)
        self.eps_det = np.zeros(n)
        self._eps_paper = 0.0
        self.alarm = False
        self.detection_time: float | None = None
        self.isolated = np.zeros(m, dtype=bool)
        self._prev: tuple[np.ndarray, np.ndarray, Terms] | None = None
        self._acc_prev: np.ndarray | None = None

    def copy(self) -> FaultObserver:
        """An independent observer in the same state (it shares only robot and config)."""
        new = copy.copy(self)
        for name in ("w", "e_q", "e_v", "eps_dz", "eps_det", "isolated"):
            setattr(new, name, getattr(self, name).copy())
        return new

    @property
    def residual(self) -> float:
        return math.sqrt(self.e_q @ self.e_q + self.e_v @ self.e_v)

    # -- thresholds ------------------------------------------------------------------------
    def _eta_bound(self, terms: Terms, u_eff: np.ndarray) -> np.ndarray:
        """Componentwise bound (n,) on the velocity part of eta in state units [rad/s^2].

        u_eff: tau - F v - J^T (f_hat - w), the torque a mass error scales [N m].
        """
        eta = np.abs(terms.Minv) @ self._tau_bar_scaled
        if self._has_f_bar:
            eta += np.abs(terms.Minv @ terms.J.T) @ self._f_bar
        if self._model_gain:
            eta += self._model_gain * np.abs(terms.Minv @ u_eff)
        return eta

    def _eta_paper(self, v: np.ndarray, cfg: ThresholdConfig) -> float:
        """Eq. (27): the paper's piecewise bound, by which velocities lie in Upsilon."""
        out1, out2 = abs(v[0]) > cfg.upsilon, abs(v[1]) > cfg.upsilon
        lv = cfg.levels
        return lv[0] if out1 and out2 else lv[1] if out1 else lv[2] if out2 else lv[3]

    def _threshold(self, cfg: ThresholdConfig, eps: np.ndarray, r: float) -> float:
        """The threshold on r = ||e_x||. A componentwise bound is reported as the norm
        threshold that r crosses exactly when some |e_i| crosses eps_i + floor."""
        if cfg.kind == "constant":
            return cfg.value
        if cfg.kind == "paper":
            return self._eps_paper
        norm_bound = math.sqrt(eps @ eps) + cfg.floor
        if not cfg.componentwise or r == 0.0:
            return norm_bound  # at r = 0 every positive threshold is the same test
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = max(
                float(np.max(np.abs(self.e_v) / (eps + cfg.floor))),
                float(np.max(np.abs(self.e_q))) / cfg.floor if cfg.floor > 0 else 0.0,
            )
        return r / ratio if ratio > 0 else norm_bound

    def _project(self, w: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        if cfg.projection == "box":
            return np.minimum(np.maximum(w, cfg.lower), cfg.upper)
        norm = math.sqrt(w @ w)
        return w * (cfg.radius / norm) if norm > cfg.radius else w

    # -- the step --------------------------------------------------------------------------
    def update(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f_measured: np.ndarray | None,
        terms: Terms | None = None,
    ) -> Estimate:
        """Take the state measured now and what acted during the period that just ended.

        q (nq,), v (n,): measured state now; tau (n,) [N m]: the torque applied during the
        last period; f_measured (m,) [N]: the force reading held during it (the one the
        controller used). Both are ignored on the first call. terms: ``robot.terms(q, v)``
        if the caller already has it (the controller does), to avoid computing it twice.
        """
        if terms is None:
            terms = self.robot.terms(q, v)
        cfg = self.cfg
        self.t += self.dt
        adapting = False
        prev = self._prev
        if prev is not None and tau is not None and f_measured is not None:
            q0, v0, T = prev
            # model prediction of the state rate over the period, Eq. (13) with w held
            u_eff = tau - T.J.T @ (f_measured - self.w)  # tau - J^T (f_hat - w)
            acc = T.Minv @ (u_eff - T.bias)  # the model's acceleration over the period
            d_v = (v - v0) * self._inv_dt - acc
            u_eff -= T.friction  # what a mass error scales: tau - F v - J^T (f_hat - w)
            dq = q - q0 if self._euclidean else self.robot.difference(q0, q)
            d_q = dq * self._inv_dt - 0.5 * (v0 + v)
            int_e = self._psi_v * self.e_v + self._int_d * d_v
            self.e_q = self._phi_q * self.e_q + self._psi_q * d_q
            self.e_v = self._phi_v * self.e_v + self._psi_v * d_v
            # thresholds (16): exact discrete filters of the bounds, held over the period
            if self._uses_bound:
                eta = self._eta_bound(T, u_eff)
                # sampling: the true acceleration moves within the period while the model's is
                # held; half its change over the last period bounds that to first order
                if self._acc_prev is not None:
                    eta += 0.5 * np.abs(acc - self._acc_prev)
                self._acc_prev = acc
                eta *= self._psi_v
                if cfg.dead_zone.kind == "bound":
                    self.eps_dz = self._phi_v * self.eps_dz + eta
                if cfg.detection.kind == "bound":  # the same filter: share it when both are
                    self.eps_det = (
                        self.eps_dz if self._share_eps else self._phi_v * self.eps_det + eta
                    )
            if self._paper is not None:
                eta_p = self._eta_paper(v0, self._paper)
                self._eps_paper = self._phi_min * self._eps_paper + self._psi_min * eta_p
            e_q, e_v = self.e_q, self.e_v
            r = math.sqrt(e_q @ e_q + e_v @ e_v)
            thr_dz = self._threshold(cfg.dead_zone, self.eps_dz, r)
            thr_det = (
                thr_dz if self._same_bound else self._threshold(cfg.detection, self.eps_det, r)
            )
            if not self.alarm and self.t >= cfg.detection_start and r > thr_det:
                self.alarm = True
                self.detection_time = self.t
            # dead zone (18) and the optional gate on detection (Section 4.3)
            if r > thr_dz and (self._ungated or self.alarm):
                # (17): w' = -Gamma h^T D(e) = Gamma J M^-1 D_v(e), integrated over the period.
                # w's own ramp during the period feeds back through e (the coupling of (19)):
                # solve for it, linearly implicit, so the step stays accurate at large Gamma.
                JM = T.J @ T.Minv  # (m, n)
                GJM = self._Gamma @ JM
                MJt = JM.T  # M^-1 J^T, M^-1 being symmetric
                A = self._eye_m + GJM @ (self._ramp_K[:, None] * MJt)
                dw = lapack.dgesv(A, GJM @ int_e)[2]  # np.linalg.solve costs 3x more here
                w_new = self._project(self.w + dw)
                self.e_v = self.e_v - self._ramp_L * (MJt @ (w_new - self.w))
                self.w = w_new
                adapting = True
            if self.alarm:
                self.isolated |= np.abs(self.w) > cfg.isolation
        else:
            r = self.residual
            thr_det = self._threshold(cfg.detection, self.eps_det, r)
            thr_dz = self._threshold(cfg.dead_zone, self.eps_dz, r)
        self._prev = (q.copy(), v.copy(), terms)
        return Estimate(
            self.t,
            r,
            thr_det,
            thr_dz,
            self.alarm,
            self.detection_time,
            self.isolated.copy(),
            self.w.copy(),
            adapting,
        )
