"""Accommodation, Section 4.3: the fault estimate w is subtracted from the measured force.

The policy decides each period whether to accommodate, and with what: ``activation``
'after_detection' (once the alarm latched) or 'always'; ``correct_feedforward`` also
corrects the J^T f term of Eq. (9), not only the impedance filter's input (docs/paper.md).
With a settle window, only an estimate that has settled is used, frozen at the value it
settled at: a fault whose estimate keeps moving (spikes, noise) is not accommodated
blindly. ``accommodate`` is the one implementation, called by both simulation engines.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.frozen import record
from ..core.jit import subkernel
from ..core.schema import REQUIRED

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = [
    "AccommodationConfig",
    "AccommodationParams",
    "accommodate",
    "accommodation_params",
    "new_accommodation_state",
]


@record
class AccommodationConfig:
    """Section 4.3: activation 'after_detection' or 'always'; correct_feedforward also
    subtracts w from the J^T f term of Eq. (9). settle_window [s] > 0: accommodate only with
    an estimate that moved less than settle_tolerance [N] over the last window, frozen there
    (0: accommodate with w as it is)."""

    activation: str
    correct_feedforward: bool
    settle_window: float = 0.0
    settle_tolerance: float = 0.0

    @classmethod
    def parse(cls, sec: Section) -> AccommodationConfig:
        """The ``accommodation`` section."""
        settle = sec.section("settle", required=False)
        window = settle.number("window", 0.0, nonneg=True)
        tolerance = settle.number("tolerance", 0.0 if window == 0 else REQUIRED, nonneg=True)
        cfg = cls(
            activation=sec.choice("activation", ("after_detection", "always"), "after_detection"),
            correct_feedforward=sec.boolean("correct_feedforward", True),
            settle_window=window,
            settle_tolerance=tolerance,
        )
        settle.done()
        sec.done()
        return cfg


class AccommodationParams(NamedTuple):
    enabled: bool  # this run accommodates (the 'accommodated' scenario)
    always: bool  # from the first sample, not only after the alarm
    correct_feedforward: bool
    window: float  # [s]; 0: no settling
    tolerance: float  # [N]


# the policy's state: [has a frozen value, has a reference, time of the reference], then the
# reference estimate (m,) and the frozen one (m,)
HAS_FROZEN, HAS_REF, T_REF = range(3)


def accommodation_params(cfg: AccommodationConfig, enabled: bool) -> AccommodationParams:
    return AccommodationParams(
        enabled,
        cfg.activation == "always",
        cfg.correct_feedforward,
        float(cfg.settle_window),
        float(cfg.settle_tolerance),
    )


def new_accommodation_state(m: int) -> np.ndarray:
    return np.zeros(3 + 2 * m)


@subkernel
def accommodate(
    P: AccommodationParams,
    state: np.ndarray,
    t: float,
    alarm: bool,
    w: np.ndarray,
    f_measured: np.ndarray,
    f_filter: np.ndarray,
    f_feedforward: np.ndarray,
    used: np.ndarray,
    allowed: bool = True,
) -> bool:
    """The forces the controller uses at time t [s]: f_filter drives the impedance filter,
    f_feedforward enters J^T f of Eq. (9); used (m,): the estimate subtracted (zero when
    none). allowed: False while the contact diagnosis has not declared a sensor fault
    (``fdi.observers.momentum_params``): a contact is never accommodated. True when an estimate was
    subtracted."""
    m = w.shape[0]
    on = P.enabled and allowed and (P.always or alarm)
    if P.window > 0.0 and not on:
        state[HAS_REF] = state[HAS_FROZEN] = 0.0  # settling counts from when it may act
    elif P.window > 0.0:
        # every window, compare w with its value a window ago: settled if it moved less than
        # the tolerance, and then frozen there until it settles elsewhere
        if state[HAS_REF] == 0.0 or t - state[T_REF] >= P.window - 1e-12:
            if state[HAS_REF] != 0.0:
                moved = 0.0
                for i in range(m):
                    moved += (w[i] - state[3 + i]) ** 2
                if math.sqrt(moved) <= P.tolerance:
                    for i in range(m):
                        state[3 + m + i] = w[i]
                    state[HAS_FROZEN] = 1.0
            for i in range(m):
                state[3 + i] = w[i]
            state[HAS_REF], state[T_REF] = 1.0, t
        on = on and state[HAS_FROZEN] != 0.0
    for i in range(m):
        used[i] = (state[3 + m + i] if P.window > 0.0 else w[i]) if on else 0.0
        corrected = f_measured[i] - used[i]
        f_filter[i] = corrected
        f_feedforward[i] = corrected if P.correct_feedforward else f_measured[i]
    return on
