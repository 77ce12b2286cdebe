"""The human-interaction force f_ext of Eq. (1).

Sign: as in Eq. (1), f_ext is the force the end effector exerts ON the person (the
reaction that enters the robot as -J^T f_ext). The arm therefore yields along -f_ext:
the impedance filter moves the set point by -Kd^-1 f_ext at rest. See docs/model.md.
"""

from __future__ import annotations

import math

import numpy as np

from .config import InteractionConfig

__all__ = ["Interaction"]


class Interaction:
    """f_ext(t, p, dp), (m,) [N].

    'tanh' is the paper's amplitude * tanh(rate t) (Section 5.1); 'constant', 'step' (from
    onset), 'ramp' (from onset over duration) and 'sine' depend on time only. 'hand' is a
    spring-damper hand holding the end effector at an anchor, offset from the start
    position ``p0``: the hand pulls with Kh (anchor - p) - Dh dp, so f_ext is minus that.
    """

    def __init__(self, cfg: InteractionConfig, p0: np.ndarray) -> None:
        self.cfg = cfg
        self.anchor = np.asarray(p0, dtype=float) + cfg.offset
        self._zero = np.zeros_like(self.anchor)
        self.depends_on_state = cfg.kind == "hand"

    def __call__(self, t: float, p: np.ndarray, dp: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        kind = cfg.kind
        if kind == "tanh":
            return cfg.amplitude * math.tanh(cfg.rate * t)
        if kind == "constant":
            return cfg.amplitude.copy()
        if kind == "step":
            return cfg.amplitude.copy() if t >= cfg.onset else self._zero.copy()
        if kind == "ramp":
            return cfg.amplitude * min(max((t - cfg.onset) / cfg.duration, 0.0), 1.0)
        if kind == "sine":
            return cfg.amplitude * np.sin(2.0 * np.pi * cfg.frequency * t)
        if kind == "hand":
            return cfg.stiffness * (p - self.anchor) + cfg.damping * dp
        return self._zero.copy()
