"""Artificial potentials U_p(xi) of Eq. (10), meeting the three conditions of Section 3.

Each kind is a class below and a branch of ``potential_gradient``. ``quadratic`` is the
paper's 1/2 xi^T Kp xi (Eq. 11); ``saturating`` bounds the restoring force per axis.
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
    "POTENTIALS",
    "Potential",
    "QuadraticPotential",
    "SaturatingPotential",
    "potential_gradient",
    "potential_value",
]

POTENTIALS: Registry[Potential] = Registry("potential")


class Potential(Kind):
    """U_p(xi); ``params(Kp)`` combines the kind's values with the gains Kp (m, m)."""

    keys: ClassVar[tuple[str, ...]]

    def params(self, Kp: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError

    def value(self, Kp: np.ndarray, xi: np.ndarray) -> float:
        return float(potential_value(self.code, self.params(Kp), np.asarray(xi, dtype=float)))

    def gradient(self, Kp: np.ndarray, xi: np.ndarray) -> np.ndarray:
        out = np.zeros(len(xi))
        potential_gradient(self.code, self.params(Kp), np.asarray(xi, dtype=float), out)
        return out


@POTENTIALS.register
@record
class QuadraticPotential(Potential):
    """U = 1/2 xi^T Kp xi, the paper's choice: grad U = Kp xi (Eq. 11)."""

    kind = "quadratic"
    code = 0
    keys = ()

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> QuadraticPotential:
        return cls()

    def params(self, Kp: np.ndarray | None = None) -> np.ndarray:
        assert Kp is not None
        return np.array(Kp, dtype=float).ravel()


@POTENTIALS.register
@record
class SaturatingPotential(Potential):
    """U = sum_i k_i s^2 log cosh(xi_i / s): grad U = Kp s tanh(xi / s), Kp diagonal.

    Quadratic for |xi| << s, linear beyond, so the restoring force per axis never exceeds
    k_i s [N]: near a person, a large impedance error cannot turn into a large push.
    saturation: s [m].
    """

    kind = "saturating"
    code = 1
    keys = ("saturation",)
    saturation: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> SaturatingPotential:
        return cls(sec.number("saturation", positive=True))

    def params(self, Kp: np.ndarray | None = None) -> np.ndarray:
        assert Kp is not None
        return np.concatenate([[self.saturation], np.diag(np.asarray(Kp, dtype=float))])


@kernel
def potential_gradient(code: int, p: np.ndarray, xi: np.ndarray, out: np.ndarray) -> None:
    """out (m,) = grad U_p(xi) [N]."""
    m = xi.shape[0]
    if code == 0:  # quadratic: p = Kp row-major
        for i in range(m):
            s = 0.0
            for j in range(m):
                s += p[i * m + j] * xi[j]
            out[i] = s
    elif code == 1:  # saturating: p = [s, k_1..k_m]
        s = p[0]
        for i in range(m):
            out[i] = p[1 + i] * s * math.tanh(xi[i] / s)
    else:
        raise ValueError("potential_gradient: unknown potential kind code")


@kernel
def potential_value(code: int, p: np.ndarray, xi: np.ndarray) -> float:
    """U_p(xi) [J]."""
    m = xi.shape[0]
    u = 0.0
    if code == 0:
        for i in range(m):
            for j in range(m):
                u += 0.5 * xi[i] * p[i * m + j] * xi[j]
    elif code == 1:
        s = p[0]
        for i in range(m):
            u += p[1 + i] * s * s * math.log(math.cosh(xi[i] / s))
    else:
        raise ValueError("potential_value: unknown potential kind code")
    return u
