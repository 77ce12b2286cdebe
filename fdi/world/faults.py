"""Force-sensor fault profiles, Eq. (12): the sensor reads f_hat = f_ext + delta_f.

The paper's model is the additive ``bias`` (Eq. 28) and a slowly time-varying ``drift``.
The others lie outside that model and serve to measure robustness: ``gain`` (a scale
error), ``stuck`` (the reading freezes at onset), ``spikes`` (one-sample outliers every
period) and ``noise`` (extra white noise after onset). Each kind is a class below and a
branch of ``fault_reading``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..core.frozen import record
from ..core.jit import kernel
from ..core.kinds import Dims, Kind, Registry

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["FAULTS", "Bias", "Drift", "Fault", "Gain", "Noise", "Spikes", "Stuck", "fault_reading"]

FAULTS: Registry[Fault] = Registry("fault")


class Fault(Kind):
    """A fault of the force reading from ``onset`` [s] on. ``keys``: its config keys."""

    onset: float
    keys: ClassVar[tuple[str, ...]]
    uses_noise: ClassVar[bool] = False  # draws standard normals (one per axis and sample)

    def params(self) -> np.ndarray:
        """[onset, then the kind's own values], the layout ``fault_reading`` reads."""
        return np.concatenate([[self.onset], self._values()]).astype(float)

    def _values(self) -> np.ndarray:
        raise NotImplementedError


def _onset(sec: Section) -> float:
    return sec.number("onset", nonneg=True)


@FAULTS.register
@record
class Bias(Fault):
    """f_hat = f + value from onset (Eq. 28). value (m,) [N]."""

    kind = "bias"
    code = 0
    keys = ("onset", "value")
    onset: float
    value: np.ndarray  # (m,)

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Bias:
        return cls(_onset(sec), sec.vector("value", dims.m))

    def _values(self) -> np.ndarray:
        return self.value


@FAULTS.register
@record
class Drift(Fault):
    """f_hat = f + value min((t - onset) / duration, 1): a bias that builds up linearly."""

    kind = "drift"
    code = 1
    keys = ("onset", "value", "duration")
    onset: float
    value: np.ndarray  # (m,) [N]
    duration: float  # [s]

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Drift:
        return cls(_onset(sec), sec.vector("value", dims.m), sec.number("duration", positive=True))

    def _values(self) -> np.ndarray:
        return np.concatenate([self.value, [self.duration]])


@FAULTS.register
@record
class Gain(Fault):
    """f_hat = scale f: a calibration (scale) error."""

    kind = "gain"
    code = 2
    keys = ("onset", "scale")
    onset: float
    scale: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Gain:
        return cls(_onset(sec), sec.number("scale", nonneg=True))

    def _values(self) -> np.ndarray:
        return np.array([self.scale])


@FAULTS.register
@record
class Stuck(Fault):
    """The reading freezes at its value at onset."""

    kind = "stuck"
    code = 3
    keys = ("onset",)
    onset: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Stuck:
        return cls(_onset(sec))

    def _values(self) -> np.ndarray:
        return np.zeros(0)


@FAULTS.register
@record
class Spikes(Fault):
    """value [N] added for one sample every period [s] from onset: outliers."""

    kind = "spikes"
    code = 4
    keys = ("onset", "value", "period")
    onset: float
    value: np.ndarray  # (m,)
    period: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Spikes:
        return cls(_onset(sec), sec.vector("value", dims.m), sec.number("period", positive=True))

    def _values(self) -> np.ndarray:
        return np.concatenate([self.value, [self.period]])


@FAULTS.register
@record
class Noise(Fault):
    """Extra white noise of standard deviation std (m,) [N] from onset."""

    kind = "noise"
    code = 5
    keys = ("onset", "std")
    uses_noise = True
    onset: float
    std: np.ndarray  # (m,)

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Noise:
        return cls(_onset(sec), sec.vector("std", dims.m, nonneg=True))

    def _values(self) -> np.ndarray:
        return self.std


@kernel
def fault_reading(
    code: int,
    p: np.ndarray,
    held: np.ndarray,
    t: float,
    dt: float,
    f: np.ndarray,
    noise: np.ndarray,
    k: int,
    out: np.ndarray,
) -> None:
    """out (m,): the faulty reading at time t [s] of the healthy reading f (m,) [N].

    p: the kind's ``params()``; held (m + 1,): the stuck value and whether it is set;
    noise (steps, m): standard normals, row k for this sample (kind ``noise`` only); dt:
    control period [s] (spikes last one sample).
    """
    m = f.shape[0]
    onset = p[0]
    if t < onset:
        for i in range(m):
            out[i] = f[i]
        return
    if code == 0:  # bias
        for i in range(m):
            out[i] = f[i] + p[1 + i]
    elif code == 1:  # drift
        s = min((t - onset) / p[1 + m], 1.0)
        for i in range(m):
            out[i] = f[i] + p[1 + i] * s
    elif code == 2:  # gain
        for i in range(m):
            out[i] = p[1] * f[i]
    elif code == 3:  # stuck
        if held[m] == 0.0:
            for i in range(m):
                held[i] = f[i]
            held[m] = 1.0
        for i in range(m):
            out[i] = held[i]
    elif code == 4:  # spikes
        every = max(1, round(p[1 + m] / dt))
        sample = round((t - onset) / dt)
        hit = sample % every == 0
        for i in range(m):
            out[i] = f[i] + p[1 + i] if hit else f[i]
    elif code == 5:  # noise
        for i in range(m):
            out[i] = f[i] + p[1 + i] * noise[k, i]
    else:
        raise ValueError("fault_reading: unknown fault kind code")
