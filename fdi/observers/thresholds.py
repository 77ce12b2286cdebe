"""Thresholds on the observer's residual e_x = x - xhat: the dead zone epsilon(t) of
Eq. (18) and the detection threshold are each one of these kinds.

Each kind is a class below and a branch of ``threshold_advance`` (its filter, Eq. 16,
once per period) and ``threshold_value`` (the threshold on ||e_x|| it reports). A
threshold keeps its state in one array of 2n entries (``eps``), one per component of e_x.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.jit import kernel, subkernel
from ..core.kinds import Dims, Kind, Registry

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "THRESHOLDS",
    "BoundThreshold",
    "ConstantThreshold",
    "PaperThreshold",
    "Threshold",
    "exceeds",
    "threshold_advance",
    "threshold_value",
]

THRESHOLDS: Registry[Threshold] = Registry("threshold")


class Threshold(Kind):
    """A threshold on ||e_x||; ``uses_bound``: built from the declared uncertainty."""

    keys: ClassVar[tuple[str, ...]]
    uses_bound: ClassVar[bool] = False


@THRESHOLDS.register
@record
class ConstantThreshold(Threshold):
    """||e_x|| against a constant value (Section 5.2 uses 0.05)."""

    kind = "constant"
    code = 0
    keys = ("value",)
    value: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> ConstantThreshold:
        return cls(sec.number("value", nonneg=True))

    def params(self) -> np.ndarray:
        return np.array([self.value])


@THRESHOLDS.register
@record
class PaperThreshold(Threshold):
    """Eq. (16) with Eq. (27)'s piecewise bound: eta-bar is one of ``levels`` by which of
    the two joint velocities lie in the neighbourhood [-upsilon, upsilon] [rad/s], filtered
    with the slowest gain lambda_m. Written for n = 2 joints."""

    kind = "paper"
    code = 1
    keys = ("levels", "upsilon")
    levels: tuple[float, float, float, float]
    upsilon: float

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> PaperThreshold:
        if dims.n != 2:
            raise ConfigError(
                f"{sec.key('kind')}: got 'paper', but Eq. (27) is written for n=2 joints and "
                f"this arm has n={dims.n}; expected 'bound' or 'constant'"
            )
        lv = sec.vector("levels", 4, [10.0, 9.8, 2.0, 0.0], nonneg=True, broadcast=False)
        return cls(
            (float(lv[0]), float(lv[1]), float(lv[2]), float(lv[3])),
            sec.number("upsilon", nonneg=True),
        )

    def params(self) -> np.ndarray:
        return np.array([*self.levels, self.upsilon])


@THRESHOLDS.register
@record
class BoundThreshold(Threshold):
    """The sampled-data bound of the residual (docs/paper.md): the exact discrete filter
    (Eq. 16) of the declared uncertainty per component of e_x, plus what enters e_x directly
    (velocity noise), times (1 + margin), plus floor.

    test 'norm': ||e_x|| against the norm of the per-component bounds; 'componentwise':
    every |e_i| against its own bound. margin: relative, for what the first-order terms of
    the bound leave out; floor: absolute [rad, rad/s] (default 0).
    """

    kind = "bound"
    code = 2
    keys = ("margin", "floor", "test")
    uses_bound = True
    floor: float = 0.0
    componentwise: bool = False
    margin: float = 0.0

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> BoundThreshold:
        floor = sec.number("floor", 0.0, nonneg=True)
        test = sec.choice("test", ("norm", "componentwise"), "norm")
        margin = sec.number("margin", 0.0, nonneg=True)
        return cls(floor, test == "componentwise", margin)

    def params(self) -> np.ndarray:
        return np.array([self.floor, 1.0 if self.componentwise else 0.0, self.margin])


@kernel
def threshold_advance(
    code: int,
    p: np.ndarray,
    eps: np.ndarray,
    eta: np.ndarray,
    phi: np.ndarray,
    psi: np.ndarray,
    v0: np.ndarray,
    phi_min: float,
    psi_min: float,
) -> None:
    """Advance the threshold's filter by one period.

    eps (2n,): its state; eta (2n,): the declared bound on the residual's rate over the
    period (kind 'bound'); phi, psi (2n,): exp(-Lambda dt) and Lambda^-1 (I - phi); v0:
    the velocity at the period's start (kind 'paper'); phi_min, psi_min: phi and psi of
    the slowest gain lambda_m (kind 'paper').
    """
    if code == 0:
        return
    if code == 1:
        out1, out2 = abs(v0[0]) > p[4], abs(v0[1]) > p[4]
        lv = p[0] if out1 and out2 else (p[1] if out1 else (p[2] if out2 else p[3]))
        eps[0] = phi_min * eps[0] + psi_min * lv
    elif code == 2:
        for i in range(eps.shape[0]):
            eps[i] = phi[i] * eps[i] + psi[i] * eta[i]
    else:
        raise ValueError("threshold_advance: unknown threshold kind code")


@kernel
def threshold_value(
    code: int, p: np.ndarray, eps: np.ndarray, direct: np.ndarray, e: np.ndarray, r: float
) -> float:
    """The threshold on r = ||e|| that the residual e (2n,) is tested against; direct (2n,):
    the part of the bound that enters e without the filter (kind 'bound').

    A componentwise bound is reported as the norm threshold that r crosses exactly when
    some |e_i| crosses its own bound, so one residual and one threshold describe it.
    """
    if code == 0:
        return p[0]
    if code == 1:
        return eps[0]
    if code != 2:
        raise ValueError("threshold_value: unknown threshold kind code")
    floor, scale = p[0], 1.0 + p[2]
    s = 0.0
    for i in range(eps.shape[0]):
        b = scale * (eps[i] + direct[i])
        s += b * b
    norm_bound = math.sqrt(s) + floor
    if p[1] == 0.0 or r == 0.0:
        return norm_bound  # at r = 0 every positive threshold is the same test
    ratio = 0.0
    for i in range(eps.shape[0]):
        bound = scale * (eps[i] + direct[i]) + floor
        if bound > 0.0:
            ratio = max(ratio, abs(e[i]) / bound)
        elif e[i] != 0.0:
            return 0.0  # a component with no bound exceeds it with any residual
    return r / ratio if ratio > 0.0 else norm_bound


@subkernel
def exceeds(r: float, threshold: float) -> bool:
    """The test itself: the residual r is strictly over the threshold."""
    return r > threshold
