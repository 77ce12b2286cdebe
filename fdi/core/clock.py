"""Sample times: the clock of a run, the same in every engine and in the summary.

A run at a whole number of hertz takes sample k at k / rate, the double nearest the
decimal time (as a log's timestamp would be): 206 / 1000 = 0.206, where 206 * 0.001 is
0.20600000000000002. Other periods take k dt.
"""

from __future__ import annotations

from .jit import kernel

__all__ = ["control_rate", "time_of"]


def control_rate(dt: float) -> float:
    """1 / dt [Hz] when dt is the period of a whole number of hertz, else 0."""
    rate = round(1.0 / dt)
    return float(rate) if rate > 0 and 1.0 / rate == dt else 0.0


@kernel
def time_of(k: int, dt: float, rate: float) -> float:
    """The time of sample k [s]: k / rate for a whole-hertz rate (so 0.206 is the double
    nearest 0.206, as a log's timestamp would be, not 206 * 0.001 = 0.20600000000000002)."""
    return k / rate if rate > 0.0 else k * dt
