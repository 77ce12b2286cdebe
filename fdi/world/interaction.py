"""The human-interaction force f_ext of Eq. (1).

Sign: as in Eq. (1), f_ext is the force the end effector exerts ON the person (the
reaction that enters the robot as -J^T f_ext). The arm therefore yields along -f_ext:
the impedance filter moves the set point by -Kd^-1 f_ext at rest. See docs/model.md.

Each kind is a class below and a branch of ``interaction_force``. ``tanh`` is the paper's
profile (Section 5.1); ``hand`` is a spring-damper hand holding the end effector at an
anchor, and is the one kind that depends on the arm's state.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..core.frozen import record
from ..core.jit import kernel
from ..core.kinds import Dims, Kind, Registry

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "INTERACTIONS",
    "Constant",
    "Hand",
    "Interaction",
    "NoForce",
    "Ramp",
    "Sine",
    "Step",
    "Tanh",
    "interaction_force",
]

INTERACTIONS: Registry[Interaction] = Registry("interaction")


class Interaction(Kind):
    """A force profile. ``params(p0)`` anchors it at the start position p0 (m,) [m]."""

    keys: ClassVar[tuple[str, ...]]
    state_dependent: ClassVar[bool] = False  # reads the end-effector position and velocity

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError


@INTERACTIONS.register
@record
class NoForce(Interaction):
    """No contact: f_ext = 0."""

    kind = "none"
    code = 0
    keys = ()

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> NoForce:
        return cls()

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.zeros(0)


@INTERACTIONS.register
@record
class Tanh(Interaction):
    """amplitude tanh(rate t): the paper's 30 tanh(0.2 t) [N] (Section 5.1)."""

    kind = "tanh"
    code = 1
    keys = ("amplitude", "rate")
    amplitude: np.ndarray  # (m,) [N]
    rate: float  # [1/s]

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Tanh:
        return cls(sec.vector("amplitude", dims.m), sec.number("rate", positive=True))

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([self.amplitude, [self.rate]])


@INTERACTIONS.register
@record
class Constant(Interaction):
    """amplitude [N] at all times."""

    kind = "constant"
    code = 2
    keys = ("amplitude",)
    amplitude: np.ndarray  # (m,)

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Constant:
        return cls(sec.vector("amplitude", dims.m))

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.array(self.amplitude, dtype=float)


@INTERACTIONS.register
@record
class Step(Interaction):
    """0 before onset [s], amplitude [N] from it, for duration [s] (default: ever after;
    a short one is an impact)."""

    kind = "step"
    code = 3
    keys = ("amplitude", "onset", "duration")
    amplitude: np.ndarray  # (m,)
    onset: float
    duration: float = math.inf

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Step:
        duration = sec.optional_number("duration", positive=True)
        return cls(
            sec.vector("amplitude", dims.m),
            sec.number("onset", nonneg=True),
            math.inf if duration is None else duration,
        )

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([self.amplitude, [self.onset, self.duration]])


@INTERACTIONS.register
@record
class Ramp(Interaction):
    """From 0 at onset [s] to amplitude [N] over duration [s], then held."""

    kind = "ramp"
    code = 4
    keys = ("amplitude", "onset", "duration")
    amplitude: np.ndarray  # (m,)
    onset: float
    duration: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Ramp:
        return cls(
            sec.vector("amplitude", dims.m),
            sec.number("onset", nonneg=True),
            sec.number("duration", positive=True),
        )

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([self.amplitude, [self.onset, self.duration]])


@INTERACTIONS.register
@record
class Sine(Interaction):
    """amplitude sin(2 pi frequency t) [N], frequency [Hz]."""

    kind = "sine"
    code = 5
    keys = ("amplitude", "frequency")
    amplitude: np.ndarray  # (m,)
    frequency: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Sine:
        return cls(sec.vector("amplitude", dims.m), sec.number("frequency", positive=True))

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([self.amplitude, [self.frequency]])


@INTERACTIONS.register
@record
class Hand(Interaction):
    """A spring-damper hand holding the end effector at an anchor offset [m] from the start:
    it pulls with stiffness (anchor - p) - damping dp, so f_ext is minus that. stiffness
    [N/m], damping [N s/m], offset [m], each (m,)."""

    kind = "hand"
    code = 6
    keys = ("stiffness", "damping", "offset")
    state_dependent = True
    stiffness: np.ndarray  # (m,)
    damping: np.ndarray  # (m,)
    offset: np.ndarray  # (m,)

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Hand:
        return cls(
            sec.vector("stiffness", dims.m, nonneg=True),
            sec.vector("damping", dims.m, nonneg=True),
            sec.vector("offset", dims.m),
        )

    def params(self, p0: np.ndarray | None = None) -> np.ndarray:
        if p0 is None:
            raise ValueError("a hand is anchored at the start position: give p0")
        return np.concatenate([self.stiffness, self.damping, np.asarray(p0) + self.offset])


@kernel
def interaction_force(
    code: int, p: np.ndarray, t: float, pos: np.ndarray, vel: np.ndarray, out: np.ndarray
) -> None:
    """out (m,) = f_ext(t, p, dp) [N]; pos, vel: end-effector task coordinates and rates."""
    m = out.shape[0]
    if code == 0:  # none
        for i in range(m):
            out[i] = 0.0
    elif code == 1:  # tanh
        s = math.tanh(p[m] * t)
        for i in range(m):
            out[i] = p[i] * s
    elif code == 2:  # constant
        for i in range(m):
            out[i] = p[i]
    elif code == 3:  # step
        on = t >= p[m] and t - p[m] < p[m + 1]
        for i in range(m):
            out[i] = p[i] if on else 0.0
    elif code == 4:  # ramp
        s = min(max((t - p[m]) / p[m + 1], 0.0), 1.0)
        for i in range(m):
            out[i] = p[i] * s
    elif code == 5:  # sine
        s = math.sin(2.0 * math.pi * p[m] * t)
        for i in range(m):
            out[i] = p[i] * s
    elif code == 6:  # hand
        for i in range(m):
            out[i] = p[i] * (pos[i] - p[2 * m + i]) + p[m + i] * vel[i]
    else:
        raise ValueError("interaction_force: unknown interaction kind code")
