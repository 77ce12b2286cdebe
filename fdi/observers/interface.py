"""The interface of every streaming observer: one sample at a time, with the caller's clock.

``FaultObserver`` (the paper's PI observer) and ``ContactObserver`` (the momentum
observer and its diagnosis) both satisfy it, and the replay of a log drives any of them
through it alone (``fdi.logs.diagnosis``).
"""

from __future__ import annotations

from typing import Protocol, TypeVar, runtime_checkable

import numpy as np

from ..model.rigid_body import Terms

__all__ = ["Observer"]

E_co = TypeVar("E_co", covariant=True)


@runtime_checkable
class Observer(Protocol[E_co]):
    """An observer of a manipulator with a wrist force sensor, fed one sample at a time.

    n joints (velocity coordinates), m task axes. ``update`` takes, at time t [s], the state
    measured now (q (nq,), v (n,)), the torque applied over the period that just ended
    (tau (n,) [N m], None on the first sample) and the force reading now (f (m,) [N]), and
    returns the observer's estimate at that sample (``E_co``); ``reset`` forgets
    everything; ``acknowledge`` clears the alarm, and the observer detects again.
    """

    n: int
    m: int

    def update(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray | None,
        f: np.ndarray,
        terms: Terms | None = None,
    ) -> E_co: ...

    def reset(self) -> None: ...

    def acknowledge(self) -> None: ...
