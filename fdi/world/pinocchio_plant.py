"""The reference plant: the same equations as ``fdi.world.plant.plant_step``, integrated
the same way (classical RK4 or semi-implicit Euler, the torque held), with Pinocchio's
``aba`` for the dynamics and its joint Jacobians for a contact. It shares the friction and
the interaction force kernels with the compiled plant, and is what that plant is tested
against; the Pinocchio engine (``fdi.sim.pinocchio_engine``) runs it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.jit import as_array
from ..model.robot import Robot
from .contact import contact_force
from .interaction import interaction_force
from .joint_limits import limit_torque
from .plant import PlantParams, friction_torque

__all__ = ["Plant"]


class Plant:
    """The reference integrator: M q'' + C v + g + F v + tau_c(v) = tau - J^T f_ext through
    Pinocchio's ``aba``, with the friction and interaction force of the compiled plant."""

    def __init__(self, robot: Robot, params: PlantParams) -> None:
        self.robot = robot  # the true arm (mass scale applied)
        self.params = params
        self._fric = np.zeros(robot.nv)
        self._f = np.zeros(robot.m)
        self._dp = np.zeros(robot.m)
        self._fc = np.zeros(3)
        self._scratch = np.zeros(3)

    def friction(self, v: np.ndarray) -> np.ndarray:
        """F v + tau_c(v) (n,) [N m]; it opposes v and enters on the left of Eq. (1)."""
        out = np.zeros(len(v))
        friction_torque(self.params, as_array(v), out)
        return out

    def acceleration(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, force: tuple
    ) -> np.ndarray:
        """Joint acceleration (n,) at (t, q, v) under tau and the interaction force
        ``force`` = (kind code, parameters, state dependent)."""
        r = self.robot
        code, params, state = force
        J = pin.computeFrameJacobian(r.model, r.data, q, r.frame_id, pin.LOCAL_WORLD_ALIGNED)
        J = J[list(r.rows), :]
        placement = r.data.oMf[r.frame_id] if state else None
        p = r._coordinates(placement) if placement is not None else self._dp
        dp = J @ v if state else self._dp
        interaction_force(code, params, t, as_array(p), as_array(dp), self._f)
        friction_torque(self.params, as_array(v), self._fric)
        total = tau - J.T @ self._f
        total -= self._fric
        limit_torque(self.params.stops, as_array(q), as_array(v), total)
        if contact_force(self.params.contact, t, self._scratch, self._fc):
            total += self.contact_torque(q, self._fc)
        return pin.aba(r.model, r.data, q, v, total).copy()

    def contact_torque(self, q: np.ndarray, force: np.ndarray) -> np.ndarray:
        """J_c^T force (n,) [N m] from Pinocchio's joint Jacobian, moved to the contact point
        (the reference for ``rigid_body.point_force_torque``)."""
        r, C = self.robot, self.params.contact
        pin.computeJointJacobians(r.model, r.data, q)
        Jj = pin.getJointJacobian(r.model, r.data, C.joint, pin.LOCAL_WORLD_ALIGNED)
        oMi = r.data.oMi[C.joint]
        arm = oMi.rotation @ C.point  # from the joint's origin to the point, world frame
        Jc = Jj[:3] - pin.skew(arm) @ Jj[3:]  # v_c = v_o + omega x arm
        return Jc.T @ force

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, force: tuple
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) after one control period dt [s] from t with tau held (RK4, or
        semi-implicit Euler)."""
        r = self.robot
        h = dt / self.params.substeps
        h2, h6 = 0.5 * h, h / 6.0
        acc = self.acceleration
        for i in range(self.params.substeps):
            ti = t + i * h
            a1 = acc(ti, q, v, tau, force)
            if self.params.semi_implicit:  # v first, then q moved by the new v
                v = v + h * a1
                q = r.integrate(q, v, h)
                continue
            v2 = v + h2 * a1
            a2 = acc(ti + h2, r.integrate(q, v, h2), v2, tau, force)
            v3 = v + h2 * a2
            a3 = acc(ti + h2, r.integrate(q, v2, h2), v3, tau, force)
            v4 = v + h * a3
            a4 = acc(ti + h, r.integrate(q, v3, h), v4, tau, force)
            q = r.integrate(q, ((v2 + v3) * 2.0 + v) + v4, h6)
            v = v + h6 * (((a2 + a3) * 2.0 + a1) + a4)
        return q, v
