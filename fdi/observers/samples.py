"""What a real arm's sample may hold, checked the same way by every streaming observer.

``SampleIntake`` takes the caller's time and arrays: a time that is a finite number and
later than the last sample's, arrays of the expected shapes and of real numbers, copied
into buffers of one array type. ``plausible`` then decides whether the sample is valid:
every value finite and within what the arm can do (``SampleLimits``). A value beyond is a
corrupt sample (a bit flip, a unit error, a sensor's overflow code), not a state: it is
skipped and flagged like a NaN, so that one absurd sample cannot wreck the estimates that
follow (docs/reliability.md, "Streaming").

The limits, from the URDF and the stream policy: a bounded joint within its range
widened by the range on each side; a continuous joint's cos and sin within 1.5; a speed
within ``plausibility`` times the joint's velocity limit, a torque within ``plausibility``
times its effort limit (``MAX_SPEED`` and ``MAX_TORQUE`` where the URDF gives none); each
task-axis force within ``max_force``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..core.errors import FdiError
from ..core.jit import kernel, subkernel
from ..model.robot import Robot
from .pi_params import StreamPolicy

__all__ = ["MAX_SPEED", "MAX_TORQUE", "SampleIntake", "SampleLimits", "plausible", "sample_limits"]

_F64 = np.dtype(np.float64)

MAX_SPEED = 1.0e3  # [rad/s, m/s] where the URDF gives no velocity limit
MAX_TORQUE = 1.0e6  # [N m, N] where the URDF gives no effort limit
MAX_COORDINATE = 1.0e3  # [rad, m] a joint with no position limits


class SampleLimits(NamedTuple):
    """The box a valid sample lies in (``sample_limits``)."""

    q_lo: np.ndarray  # (nq,)
    q_hi: np.ndarray  # (nq,)
    v_max: np.ndarray  # (n,)
    tau_max: np.ndarray  # (n,)
    f_max: np.ndarray  # (m,)


def sample_limits(robot: Robot, policy: StreamPolicy) -> SampleLimits:
    """The limits of a valid sample of ``robot`` under ``policy``."""
    model = robot.model
    lo, hi = robot.limits  # -inf / inf where unbounded (continuous joints included)
    span = hi - lo
    q_lo = np.where(np.isfinite(span), lo - span, -MAX_COORDINATE)
    q_hi = np.where(np.isfinite(span), hi + span, MAX_COORDINATE)
    for j in model.joints[1:]:
        if j.nq == 2:  # continuous: (cos, sin)
            q_lo[j.idx_q : j.idx_q + 2], q_hi[j.idx_q : j.idx_q + 2] = -1.5, 1.5

    def joint_limit(urdf: np.ndarray, default: float) -> np.ndarray:
        given = np.asarray(urdf, dtype=float)
        known = np.isfinite(given) & (given > 0)
        return np.where(known, policy.plausibility * np.where(known, given, 0.0), default)

    return SampleLimits(
        q_lo=np.ascontiguousarray(q_lo, dtype=float),
        q_hi=np.ascontiguousarray(q_hi, dtype=float),
        v_max=joint_limit(model.velocityLimit, MAX_SPEED),
        tau_max=joint_limit(model.effortLimit, MAX_TORQUE),
        f_max=np.full(robot.m, float(policy.max_force)),
    )


@subkernel
def _within(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not lo[i] <= x[i] <= hi[i]:  # NaN fails too
            return False
    return True


@subkernel
def _bounded(x: np.ndarray, bound: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound[i]:  # NaN fails too
            return False
    return True


@kernel
def plausible(
    L: SampleLimits,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    f: np.ndarray,
    have_tau: bool,
) -> bool:
    """The sample is finite and within the limits (tau only when ``have_tau``)."""
    return (
        _within(q, L.q_lo, L.q_hi)
        and _bounded(v, L.v_max)
        and _bounded(f, L.f_max)
        and (not have_tau or _bounded(tau, L.tau_max))
    )


class SampleIntake:
    """The caller's samples into buffers, checked: one per streaming observer.

    ``take`` refuses, with an FdiError naming the argument, a time that is not a finite
    number or not after the last one's (valid or not), an array of the wrong shape, and
    values that are not real numbers (complex ones included); it copies the sample into
    ``q``, ``v``, ``tau`` and ``f``.
    """

    def __init__(self, nq: int, n: int, m: int, force: str = "f") -> None:
        self.q, self.v, self.tau, self.f = np.zeros(nq), np.zeros(n), np.zeros(n), np.zeros(m)
        self._force = force  # the force argument's name, in errors
        self.t_seen = math.nan  # the last sample's time, valid or not [s]

    def forget(self) -> None:
        self.t_seen = math.nan

    @staticmethod
    def _copy(name: str, x: object, buf: np.ndarray) -> None:
        a = x if isinstance(x, np.ndarray) else np.asarray(x)
        if a.shape != buf.shape:
            raise FdiError(f"update: {name} has shape {a.shape}, expected {buf.shape}")
        if a.dtype.kind not in "fiub":
            raise FdiError(f"update: {name} has dtype {a.dtype}, expected real numbers")
        buf[...] = a

    def own(self, name: str, x: object, buf: np.ndarray) -> np.ndarray:
        """x itself when it is already of the one array type the kernels take (float64,
        C-contiguous, buf's shape: the kernel only reads it), else checked and copied
        into buf: the copy costs more than the maths of a small arm's sample."""
        if (
            type(x) is np.ndarray
            and x.dtype is _F64
            and x.shape == buf.shape
            and x.flags.c_contiguous
        ):
            return x
        self._copy(name, x, buf)
        return buf

    def check_time(self, t: Any) -> float:
        """The time of the next sample [s], refused unless a finite number after the last
        one's; ``t_seen`` becomes it."""
        try:
            time = float(t)
        except (TypeError, ValueError):
            raise FdiError(f"update: t = {t!r}, expected a time [s]") from None
        if not math.isfinite(time):
            raise FdiError(f"update: t = {time}, expected a finite time [s]")
        if not time > self.t_seen and not math.isnan(self.t_seen):
            raise FdiError(
                f"update: t = {time!r} s is not after the previous sample's "
                f"{self.t_seen!r} s; timestamps must increase"
            )
        return time

    def take(self, t: Any, q: object, v: object, tau: object | None, f: object) -> float:
        """Check and copy one sample; its time [s] as a float."""
        time = self.check_time(t)
        self._copy("q", q, self.q)
        self._copy("v", v, self.v)
        self._copy(self._force, f, self.f)
        if tau is not None:
            self._copy("tau", tau, self.tau)
        self.t_seen = time
        return time
