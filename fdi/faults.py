"""Force-sensor fault profiles, Eq. (12): the sensor reads f_hat = f_ext + delta_f.

The paper's model is the additive 'bias' (Eq. 28) and a slowly time-varying 'drift'. The
others lie outside that model and serve to measure robustness: 'gain' (a scale error),
'stuck' (the reading freezes at onset), 'spikes' (one-sample outliers every period) and
'noise' (extra white noise after onset).
"""

from __future__ import annotations

import numpy as np

from .config import FaultConfig

__all__ = ["SensorFault"]


class SensorFault:
    """Turns the healthy sensor reading into the faulty one; ``reset()`` forgets a stuck value."""

    def __init__(self, cfg: FaultConfig, rng: np.random.Generator, dt: float) -> None:
        self.cfg = cfg
        self.rng = rng
        self.dt = dt  # control period [s]: spikes last one sample
        self._every = max(1, round(cfg.period / dt))
        self._held: np.ndarray | None = None

    def reset(self) -> None:
        self._held = None

    def active(self, t: float) -> bool:
        return t >= self.cfg.onset

    def __call__(self, t: float, f_sensor: np.ndarray) -> np.ndarray:
        """The faulty reading at time t [s] of the healthy reading ``f_sensor`` (m,) [N]."""
        cfg = self.cfg
        if t < cfg.onset:
            return f_sensor
        kind = cfg.kind
        if kind == "bias":
            return f_sensor + cfg.value
        if kind == "drift":
            return f_sensor + cfg.value * min((t - cfg.onset) / cfg.duration, 1.0)
        if kind == "gain":
            return cfg.scale * f_sensor
        if kind == "stuck":
            if self._held is None:
                self._held = f_sensor.copy()
            return self._held.copy()
        if kind == "spikes":
            sample = round((t - cfg.onset) / self.dt)
            return f_sensor + cfg.value if sample % self._every == 0 else f_sensor
        return f_sensor + cfg.std * self.rng.standard_normal(f_sensor.shape)
