"""A working posture for an arm: inside its joint limits with a margin, away from
singularity, holding itself up within its effort limits.

The observer identifies a wrist-force fault through J^T: near a singularity some force
directions vanish from the joint torques, and the controller's damping takes over. The
search draws configurations inside the limits (the neutral one first), keeps those whose
gravity torque is within ``effort_share`` of each effort limit, and returns the one with
the largest smallest singular value of the task Jacobian, sigma_min(J) [m], the measure
tests/test_configs.py holds the shipped configs' postures to (docs/arms.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.errors import ModelError
from .robot import Robot

__all__ = ["Posture", "working_posture"]


class Posture(NamedTuple):
    """q (nq,) the configuration; angles (nv,) the same as joint coordinates from the
    neutral configuration [rad, m] (what ``initial.q`` takes); sigma_min [m] of the task
    Jacobian there; candidates: how many were compared."""

    q: np.ndarray
    angles: np.ndarray
    sigma_min: float
    candidates: int


def working_posture(
    robot: Robot,
    *,
    margin: float = 0.1,
    samples: int = 2000,
    effort_share: float = 0.5,
    seed: int = 0,
) -> Posture:
    """The best of ``samples`` configurations drawn with ``seed``, ``margin`` of each
    joint's range inside its limits, by sigma_min(J) among those whose gravity torque is
    at most ``effort_share`` of each finite effort limit."""
    if not 0.0 <= margin < 0.5:
        raise ModelError(f"working_posture: margin {margin}, expected in [0, 0.5)")
    rng = np.random.default_rng(seed)
    effort = np.asarray(robot.model.effortLimit, dtype=float)
    limited = np.isfinite(effort) & (effort > 0)
    lower, upper = robot.limits
    bounded = np.isfinite(lower) & np.isfinite(upper)  # a continuous joint has neither
    span = np.where(bounded, upper - lower, 0.0)
    lo = np.where(bounded, lower + margin * span, -np.inf)
    hi = np.where(bounded, upper - margin * span, np.inf)
    neutral = robot.neutral()
    inside = np.all((neutral >= lo) & (neutral <= hi))
    candidates = ([neutral] if inside else []) + [_draw(robot, rng, lo, hi) for _ in range(samples)]
    best, best_s = None, -1.0
    for q in candidates:
        g = robot.gravity(q)
        if np.any(np.abs(g[limited]) > effort_share * effort[limited]):
            continue
        s = float(np.linalg.svd(robot.jacobian(q), compute_uv=False).min())
        if s > best_s:
            best, best_s = q, s
    if best is None:
        raise ModelError(
            f"working_posture: none of {len(candidates)} postures holds the arm up within "
            f"{effort_share:.0%} of its effort limits"
        )
    return Posture(best.copy(), robot.difference(neutral, best), best_s, len(candidates))


def _draw(robot: Robot, rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A configuration uniform within [lo, hi] per bounded coordinate; a continuous joint
    (cos/sin) at any angle, an unbounded coordinate in [-pi, pi)."""
    q = robot.neutral()
    for joint in robot.model.joints[1:]:
        i = joint.idx_q
        if joint.nq == 2:
            a = rng.uniform(-np.pi, np.pi)
            q[i : i + 2] = np.cos(a), np.sin(a)
        elif np.isfinite(lo[i]):
            q[i] = rng.uniform(lo[i], hi[i])
        else:
            q[i] = rng.uniform(-np.pi, np.pi)
    return q
