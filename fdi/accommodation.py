"""Accommodation, Section 4.3: the fault estimate w is subtracted from the measured force.

The policy decides each period whether to accommodate, and with what: ``activation``
'after_detection' (once the alarm latched) or 'always'; ``correct_feedforward`` also
corrects the J^T f term of Eq. (9), not only the impedance filter's input (docs/paper.md).
``accommodate`` is the one implementation, called by both simulation engines.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import kernel
from .records import AccommodationConfig

__all__ = ["AccommodationParams", "accommodate", "accommodation_params"]


class AccommodationParams(NamedTuple):
    enabled: bool  # this run accommodates (the 'accommodated' scenario)
    always: bool  # from the first sample, not only after the alarm
    correct_feedforward: bool


def accommodation_params(cfg: AccommodationConfig, enabled: bool) -> AccommodationParams:
    return AccommodationParams(enabled, cfg.activation == "always", cfg.correct_feedforward)


@kernel
def accommodate(
    P: AccommodationParams,
    alarm: bool,
    w: np.ndarray,
    f_measured: np.ndarray,
    f_filter: np.ndarray,
    f_feedforward: np.ndarray,
) -> bool:
    """The forces the controller uses this period: f_filter drives the impedance filter,
    f_feedforward enters J^T f of Eq. (9). True when w was subtracted."""
    on = P.enabled and (P.always or alarm)
    for i in range(w.shape[0]):
        corrected = f_measured[i] - w[i] if on else f_measured[i]
        f_filter[i] = corrected
        f_feedforward[i] = corrected if P.correct_feedforward else f_measured[i]
    return on
