"""The compact fault set U and the projection Phi onto it (Eq. 13).

Each kind is a class below and a branch of ``project``. In discrete time the iterate is
projected after each update (docs/paper.md, deviation 7), so the estimate can never leave U.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.jit import kernel
from ..core.kinds import Dims, Kind, Registry

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["PROJECTIONS", "Ball", "Box", "Projection", "project"]

PROJECTIONS: Registry[Projection] = Registry("projection")


class Projection(Kind):
    """A compact set U that contains 0 (the healthy value of the fault)."""

    keys: ClassVar[tuple[str, ...]]

    def contains(self, w: np.ndarray, rtol: float = 1e-12) -> bool:
        """w lies in U, up to a relative tolerance (a projected point sits on the border)."""
        x = np.array(w, dtype=float)
        project(self.code, self.params(), x)
        return bool(np.allclose(x, w, rtol=rtol, atol=0.0))


@PROJECTIONS.register
@record
class Box(Projection):
    """lower <= w <= upper per axis, (m,) [N]."""

    kind = "box"
    code = 0
    keys = ("lower", "upper")
    lower: np.ndarray  # (m,)
    upper: np.ndarray  # (m,)

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Box:
        lower = sec.vector("lower", dims.m)
        upper = sec.vector("upper", dims.m)
        if np.any(lower >= upper):
            raise ConfigError(
                f"{sec.key('lower')}: got {lower.tolist()} against upper {upper.tolist()}, "
                "expected lower < upper on every axis"
            )
        if np.any(lower > 0) or np.any(upper < 0):
            raise ConfigError(
                f"{sec.key('lower')}: the box [{lower.tolist()}, {upper.tolist()}] must contain "
                "0, the healthy value of the fault"
            )
        return cls(lower, upper)

    def params(self) -> np.ndarray:
        return np.concatenate([self.lower, self.upper])


@PROJECTIONS.register
@record
class Ball(Projection):
    """||w|| <= radius [N]."""

    kind = "ball"
    code = 1
    keys = ("radius",)
    radius: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Ball:
        return cls(sec.number("radius", positive=True))

    def params(self) -> np.ndarray:
        return np.array([self.radius])


@kernel
def project(code: int, p: np.ndarray, w: np.ndarray) -> None:
    """w (m,) onto U, in place."""
    m = w.shape[0]
    if code == 0:
        for i in range(m):
            w[i] = min(max(w[i], p[i]), p[m + i])
    elif code == 1:
        s = 0.0
        for i in range(m):
            s += w[i] * w[i]
        norm = math.sqrt(s)
        if norm > p[0]:
            k = p[0] / norm
            for i in range(m):
                w[i] *= k
    else:
        raise ValueError("project: unknown projection kind code")
