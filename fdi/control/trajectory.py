"""The desired end-effector trajectory p_d(t) of Eq. (6), with its derivatives in closed form.

Each kind is a class below and a branch of ``reference``. Trajectories are anchored at the
start: ``params(p0, R0, angular)`` puts the start coordinates into the parameter vector.
Rotation entries of the task are held: R_d = exp3(offset) R0, with the rotation entries
of ``offset`` as the rotation vector [rad] (docs/model.md, "Orientation").
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.jit import kernel
from ..core.kinds import Dims, Kind, Registry
from ..core.linalg import exp3, log3

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "TRAJECTORIES",
    "Circle",
    "Hold",
    "Reference",
    "SineTrajectory",
    "Trajectory",
    "reference",
    "reference_at",
]

TRAJECTORIES: Registry[Trajectory] = Registry("trajectory")


class Reference(NamedTuple):
    """p_d and its derivatives at one instant."""

    p: np.ndarray  # (m,) [m]; log3(R_d) components on rotation entries [rad]
    dp: np.ndarray  # (m,) [m/s]; angular velocity on rotation entries [rad/s]
    ddp: np.ndarray  # (m,) [m/s^2]; [rad/s^2]
    R: np.ndarray | None = None  # (3, 3) desired orientation, for rotation entries


class Trajectory(Kind):
    """p_d(t) = base + the kind's motion, base = p0 + offset (m,)."""

    keys: ClassVar[tuple[str, ...]]
    offset: np.ndarray  # (m,) [m]; [rad] on rotation entries

    # a trajectory is anchored at the start, so its parameters need the start pose: the one
    # kind whose params take required arguments (Kind.params takes none)
    def params(  # type: ignore[override]
        self, p0: np.ndarray, R0: np.ndarray, angular: np.ndarray
    ) -> np.ndarray:
        """[base (m,), R_d (9,), the kind's values]; angular: (k, 2) pairs (task index,
        world axis) of the rotation entries."""
        base = np.asarray(p0, dtype=float) + self.offset
        R = np.zeros((3, 3))
        if len(angular):
            idx, axes = angular[:, 0], angular[:, 1]
            rotvec = np.zeros(3)
            rotvec[axes] = self.offset[idx]
            E = np.zeros((3, 3))
            exp3(rotvec, E)
            R = E @ np.asarray(R0, dtype=float)
            w = np.zeros(3)
            log3(R, w)
            base[idx] = w[axes]
        return np.concatenate([base, R.ravel(), self._values()])

    def _values(self) -> np.ndarray:
        raise NotImplementedError

    @classmethod
    def _offset(cls, sec: Section, dims: Dims) -> np.ndarray:
        return sec.vector("offset", dims.m, 0.0)


def _no_rotation_motion(sec: Section, dims: Dims, amplitude: np.ndarray) -> None:
    rot = list(dims.angular)
    if rot and np.any(amplitude[rot] != 0):
        raise ConfigError(
            f"{sec.key('amplitude')}: rotation entries {rot} are held (R_d = exp3(offset) R0); "
            "expected zero amplitude there"
        )


@TRAJECTORIES.register
@record
class Hold(Trajectory):
    """Regulation at the start position plus offset (the paper's Section 5.1)."""

    kind = "hold"
    code = 0
    keys = ("offset",)
    offset: np.ndarray

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Hold:
        return cls(cls._offset(sec, dims))

    def _values(self) -> np.ndarray:
        return np.zeros(0)


@TRAJECTORIES.register
@record
class SineTrajectory(Trajectory):
    """base + amplitude sin(2 pi frequency t), per axis: amplitude (m,) [m], frequency [Hz]."""

    kind = "sine"
    code = 1
    keys = ("offset", "amplitude", "frequency")
    offset: np.ndarray
    amplitude: np.ndarray  # (m,)
    frequency: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> SineTrajectory:
        amplitude = sec.vector("amplitude", dims.m)
        _no_rotation_motion(sec, dims, amplitude)
        return cls(cls._offset(sec, dims), amplitude, sec.number("frequency", positive=True))

    def _values(self) -> np.ndarray:
        return np.concatenate([self.amplitude, [self.frequency]])


@TRAJECTORIES.register
@record
class Circle(Trajectory):
    """A circle of radius [m] at frequency [Hz] through base, in the plane of the first two
    task axes (which must be translations), starting at base."""

    kind = "circle"
    code = 2
    keys = ("offset", "radius", "frequency")
    offset: np.ndarray
    radius: float
    frequency: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Circle:
        if dims.m < 2 or any(i < 2 for i in dims.angular):
            raise ConfigError(
                f"{sec.key('kind')}: got 'circle', expected at least two translational task "
                "axes first (the plane of the circle)"
            )
        return cls(
            cls._offset(sec, dims),
            sec.number("radius", nonneg=True),
            sec.number("frequency", positive=True),
        )

    def _values(self) -> np.ndarray:
        return np.array([self.radius, self.frequency])


@kernel
def reference(
    code: int,
    p: np.ndarray,
    t: float,
    pd: np.ndarray,
    dpd: np.ndarray,
    ddpd: np.ndarray,
    Rd: np.ndarray,
) -> None:
    """p_d (m,), its first and second derivatives and R_d (3, 3) at time t [s]."""
    m = pd.shape[0]
    for i in range(m):
        pd[i] = p[i]
        dpd[i] = 0.0
        ddpd[i] = 0.0
    for r in range(3):
        for c in range(3):
            Rd[r, c] = p[m + 3 * r + c]
    o = m + 9  # the kind's own values start here
    if code == 0:  # hold
        return
    if code == 1:  # sine
        w = 2.0 * math.pi * p[o + m]
        s, c_ = math.sin(w * t), math.cos(w * t)
        for i in range(m):
            a = p[o + i]
            pd[i] += a * s
            dpd[i] = a * w * c_
            ddpd[i] = -a * w * w * s
    elif code == 2:  # circle
        r_, w = p[o], 2.0 * math.pi * p[o + 1]
        s, c_ = math.sin(w * t), math.cos(w * t)
        pd[0] += r_ * (c_ - 1.0)
        pd[1] += r_ * s
        dpd[0], dpd[1] = -r_ * w * s, r_ * w * c_
        ddpd[0], ddpd[1] = -r_ * w * w * c_, -r_ * w * w * s
    else:
        raise ValueError("reference: unknown trajectory kind code")


def reference_at(traj: Trajectory, params: np.ndarray, t: float) -> Reference:
    """The reference of ``traj`` (with its anchored ``params``) at time t [s]."""
    m = len(params) - 9 - len(traj._values())
    out = Reference(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((3, 3)))
    reference(
        traj.code, np.ascontiguousarray(params, dtype=float), t, out.p, out.dp, out.ddp, out.R
    )
    return out
