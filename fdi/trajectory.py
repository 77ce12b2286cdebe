"""The desired end-effector trajectory p_d(t) of Eq. (6), with its derivatives in closed form."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .config import TrajectoryConfig

__all__ = ["Reference", "Trajectory"]


class Reference(NamedTuple):
    """p_d and its derivatives at one instant."""

    p: np.ndarray  # (m,) [m]
    dp: np.ndarray  # (m,) [m/s]
    ddp: np.ndarray  # (m,) [m/s^2]


class Trajectory:
    """p_d(t) anchored at the start position ``p0`` (m,) [m].

    'hold' regulates to p0 + offset; 'sine' adds amplitude sin(2 pi f t) per axis; 'circle'
    runs a circle of the given radius through p0 + offset in the plane of the first two
    task axes, starting at rest-free tangency so p_d(0) = p0 + offset.
    """

    def __init__(self, cfg: TrajectoryConfig, p0: np.ndarray) -> None:
        self.cfg = cfg
        self.base = np.asarray(p0, dtype=float) + cfg.offset
        self._zero = np.zeros_like(self.base)
        self._w = 2.0 * np.pi * cfg.frequency

    def __call__(self, t: float) -> Reference:
        cfg, w = self.cfg, self._w
        if cfg.kind == "hold":
            return Reference(self.base, self._zero, self._zero)
        if cfg.kind == "sine":
            s, c = np.sin(w * t), np.cos(w * t)
            a = cfg.amplitude
            return Reference(self.base + a * s, a * w * c, -a * w * w * s)
        r = cfg.radius
        s, c = np.sin(w * t), np.cos(w * t)
        p, dp, ddp = self.base.copy(), self._zero.copy(), self._zero.copy()
        p[0] += r * (c - 1.0)
        p[1] += r * s
        dp[0], dp[1] = -r * w * s, r * w * c
        ddp[0], ddp[1] = -r * w * w * c, -r * w * w * s
        return Reference(p, dp, ddp)
