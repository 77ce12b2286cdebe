"""The desired end-effector trajectory p_d(t) of Eq. (6), with its derivatives in closed form."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .config import TrajectoryConfig

__all__ = ["Reference", "Trajectory"]


class Reference(NamedTuple):
    """p_d and its derivatives at one instant."""

    p: np.ndarray  # (m,) [m]; log3(R_d) components on rotation entries [rad]
    dp: np.ndarray  # (m,) [m/s]; angular velocity on rotation entries [rad/s]
    ddp: np.ndarray  # (m,) [m/s^2]; [rad/s^2]
    R: np.ndarray | None = None  # (3, 3) desired orientation, for rotation entries


class Trajectory:
    """p_d(t) anchored at the start position ``p0`` (m,) [m].

    'hold' regulates to p0 + offset; 'sine' adds amplitude sin(2 pi f t) per axis; 'circle'
    runs a circle of the given radius through p0 + offset in the plane of the first two
    task axes, starting at rest-free tangency so p_d(0) = p0 + offset.
    """

    def __init__(
        self,
        cfg: TrajectoryConfig,
        p0: np.ndarray,
        R0: np.ndarray | None = None,
        angular: np.ndarray | None = None,
    ) -> None:
        """p0 (m,): start coordinates; R0 (3, 3): start orientation; angular: for each rotation
        entry of the task, (index in the task vector, world axis). The orientation is held:
        R_d = exp3(offset) R0, offset holding the rotation entries of ``cfg.offset`` [rad]."""
        self.cfg = cfg
        self.base = np.asarray(p0, dtype=float) + cfg.offset
        self.R: np.ndarray | None = None
        if angular is not None and len(angular):
            idx, axes = angular[:, 0], angular[:, 1]
            rotvec = np.zeros(3)
            rotvec[axes] = cfg.offset[idx]
            self.R = pin.exp3(rotvec) @ np.asarray(R0, dtype=float)
            self.base[idx] = pin.log3(self.R)[axes]
        self._zero = np.zeros_like(self.base)
        self._w = 2.0 * np.pi * cfg.frequency

    def __call__(self, t: float) -> Reference:
        cfg, w = self.cfg, self._w
        if cfg.kind == "hold":
            return Reference(self.base, self._zero, self._zero, self.R)
        if cfg.kind == "sine":
            s, c = np.sin(w * t), np.cos(w * t)
            a = cfg.amplitude
            return Reference(self.base + a * s, a * w * c, -a * w * w * s, self.R)
        r = cfg.radius
        s, c = np.sin(w * t), np.cos(w * t)
        p, dp, ddp = self.base.copy(), self._zero.copy(), self._zero.copy()
        p[0] += r * (c - 1.0)
        p[1] += r * s
        dp[0], dp[1] = -r * w * s, r * w * c
        ddp[0], ddp[1] = -r * w * w * c, -r * w * w * s
        return Reference(p, dp, ddp, self.R)
