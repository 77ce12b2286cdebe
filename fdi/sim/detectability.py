"""How small a sensor bias the diagnoser detects: the minimum detectable bias along a
direction, found by bisection on its size.

For each direction d (m,), the smallest size a such that a bias a d / |d| from the
config's fault onset is detected within ``window`` seconds, in the config's own run (its
posture, interaction, uncertainty). Detection is monotone in the size in practice, not in
theory (friction can hide one size and not a smaller one); the bisection reports the
boundary it converges to, to a relative tolerance. Each round runs every direction as one
batch of the compiled engine.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..core.errors import FdiError
from ..model.robot import Robot
from ..world.faults import Bias
from .batch import simulate_batch
from .experiment import Config

__all__ = ["minimum_detectable_bias"]


def minimum_detectable_bias(
    cfg: Config,
    directions: Sequence[Sequence[float]] | np.ndarray,
    *,
    window: float = 0.2,
    max_bias: float = 100.0,
    tolerance: float = 0.02,
    robot: Robot | None = None,
    workers: int | None = None,
) -> np.ndarray:
    """The minimum detectable bias [N] along each direction (k, m); inf where even
    ``max_bias`` is not detected within ``window`` [s] of the onset. tolerance: relative
    width of the final bracket."""
    d = np.asarray(directions, dtype=float)
    if d.ndim != 2 or d.shape[1] != cfg.m or not np.all(np.linalg.norm(d, axis=1) > 0):
        raise FdiError(f"directions: got shape {d.shape}, expected (k, {cfg.m}) nonzero rows")
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    onset = cfg.fault.onset
    horizon = onset + window
    sim = dataclasses.replace(cfg.simulation, horizon=horizon)
    base = dataclasses.replace(cfg, simulation=sim)
    robots = {cfg.robot: robot or cfg.robot.build()}

    def detected(sizes: np.ndarray, rows: np.ndarray) -> np.ndarray:
        configs = [
            dataclasses.replace(base, fault=Bias(onset, a * d[i]))
            for a, i in zip(sizes, rows, strict=True)
        ]
        res = simulate_batch(configs, "fault", workers=workers, robots=robots)
        delays = [r.summary.detection_delay if r.summary.detected else None for r in res]
        return np.array([d is not None and d <= window + 1e-9 for d in delays])

    k = len(d)
    lo, hi = np.zeros(k), np.full(k, float(max_bias))
    ok = detected(hi, np.arange(k))
    hi[~ok] = np.inf
    active = np.flatnonzero(ok)
    while active.size:
        mid = 0.5 * (lo[active] + hi[active])
        hit = detected(mid, active)
        hi[active[hit]] = mid[hit]
        lo[active[~hit]] = mid[~hit]
        active = active[(hi[active] - lo[active]) > tolerance * hi[active]]
    return hi
