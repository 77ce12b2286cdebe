"""The true arm that the controller and observer do not know exactly.

It is the nominal URDF with, on top: Coulomb friction that opposes motion (the paper's
uncertainty, Section 5.1, with the physical sign), an optional uniform mass/inertia scaling
(a parameter error), and the interaction force. It is integrated with RK4 substeps inside
each control period, the torque held (zero-order hold), configurations advanced with
pin.integrate so that continuous joints stay on their manifold.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
import pinocchio as pin

from .config import PlantConfig
from .robot import Robot

__all__ = ["Plant"]


def _friction(
    damping: np.ndarray, mean: np.ndarray, half: np.ndarray, inv_vc: float, coulomb: bool
) -> Callable[[np.ndarray], np.ndarray]:
    """F v + (mean + half s) s with s = tanh(v / v_c): viscous plus regularised Coulomb."""
    if not coulomb:
        return lambda v: damping * v
    tanh = np.tanh

    def friction(v: np.ndarray) -> np.ndarray:
        s = tanh(v * inv_vc)
        return (mean + half * s) * s + damping * v

    return friction


ForceFn = Callable[[float, np.ndarray, np.ndarray], np.ndarray]  # (t, p, dp) -> f_ext (m,)


class Plant:
    """Integrates M q'' + C v + g + F v + tau_c(v) = tau - J^T f_ext.

    tau_c(v) = (m + d s) s with s = tanh(v / v_c), m and d the mean and half difference of
    the positive- and negative-velocity magnitudes: sign(v) regularised over v_c [rad/s]
    (plant.coulomb.velocity) so that RK4 sees a Lipschitz right-hand side, tending to
    +f_pos for v >> v_c and -f_neg for v << -v_c. ideal=True drops it and the mass error.
    """

    def __init__(self, robot: Robot, cfg: PlantConfig, ideal: bool = False) -> None:
        self.cfg = cfg
        self.ideal = ideal
        scale = 1.0 if ideal else cfg.mass_scale
        self.robot = robot if scale == 1.0 else robot.with_mass_scale(scale)
        fpos = np.zeros(robot.nv) if ideal else np.asarray(cfg.coulomb_positive, dtype=float)
        fneg = np.zeros(robot.nv) if ideal else np.asarray(cfg.coulomb_negative, dtype=float)
        # f_C(v) sign(v) with f_C = fpos for v > 0 and fneg for v < 0, written with one tanh:
        # (mean + half_diff s) s, s = tanh(v / v_c), tends to +fpos and -fneg away from 0.
        # viscous plus Coulomb friction torque (n,) [N m], as one function with its constants
        # bound: the plant calls it four times per period
        self.friction = _friction(
            self.robot.damping,
            0.5 * (fpos + fneg),
            0.5 * (fpos - fneg),
            1.0 / cfg.coulomb_velocity,
            bool(fpos.any() or fneg.any()),
        )

    def coulomb(self, v: np.ndarray) -> np.ndarray:
        """Coulomb friction torque (n,) [N m]; it opposes v and enters on the left of Eq. (1)."""
        return self.friction(v) - self.robot.damping * v

    def acceleration(
        self, t: float, q: np.ndarray, v: np.ndarray, *, tau: np.ndarray, force: ForceFn
    ) -> np.ndarray:
        """Joint acceleration (n,) at (t, q, v) under the torque tau and the force f_ext."""
        r = self.robot
        p, J = r.kinematics(q)
        f = force(t, p, J @ v)
        total = tau - J.T @ f
        total -= self.friction(v)
        return r.forward_dynamics(q, v, total)

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, force: ForceFn
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance (q, v) from t over one control period dt [s] with tau held (RK4).

        A force with ``depends_on_state = False`` (fdi.Interaction's time profiles) is
        evaluated without the end-effector state; any other callable gets (t, p, dp).
        """
        r = self.robot
        h = dt / self.cfg.substeps
        h2, h6 = 0.5 * h, h / 6.0
        integrate = r.integrate
        if getattr(force, "depends_on_state", True):
            acc = partial(self.acceleration, tau=tau, force=force)
        else:
            # the Pinocchio calls bound once: this loop is most of a simulation's cost
            model, data, fid, rows = r.model, r.data, r.frame_id, r._rows
            jac, aba, lwa = pin.computeFrameJacobian, pin.aba, pin.LOCAL_WORLD_ALIGNED
            friction, zero = self.friction, r.zero_task

            def acc(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
                total = tau - jac(model, data, q, fid, lwa)[rows].T @ force(t, zero, zero)
                total -= friction(v)
                return aba(model, data, q, v, total).copy()

        for i in range(self.cfg.substeps):
            ti = t + i * h
            a1 = acc(ti, q, v)
            v2 = v + h2 * a1
            a2 = acc(ti + h2, integrate(q, v, h2), v2)
            v3 = v + h2 * a2
            a3 = acc(ti + h2, integrate(q, v2, h2), v3)
            v4 = v + h * a3
            a4 = acc(ti + h, integrate(q, v3, h), v4)
            q, v = self._combine(q, v, v2, v3, v4, a1, a2, a3, a4, h6)
        return q, v

    def _combine(self, q, v, v2, v3, v4, a1, a2, a3, a4, h6):  # type: ignore[no-untyped-def]
        """The RK4 update, in place on the stage buffers it owns."""
        v2 += v3
        v2 *= 2.0
        v2 += v
        v2 += v4
        a2 += a3
        a2 *= 2.0
        a2 += a1
        a2 += a4
        return self.robot.integrate(q, v2, h6), v + h6 * a2
