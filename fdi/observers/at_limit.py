"""Whether a sample is held for a joint's position limit (``LimitPolicy``).

At a stop the arm feels a reaction the model does not have, on the limited joint's row of
the dynamics. The PI observer's residual takes it in like any unmodelled torque, and its
adaptation, Eq. (17), would explain it through J^T as a force at the wrist: an estimate
off by the reaction mapped to the task (issue 24 saw 18 N on MuJoCo's Panda). Nothing
in the residual tells the two apart, so the observer holds: no adaptation and no count
toward the alarm while a joint is within the margin of a limit, nor for the hold after,
while the residual's transient decays. Off by default: the measured effect, mixed, is in
docs/model.md.
"""

from __future__ import annotations

import numpy as np

from ..core.jit import subkernel
from .pi_params import LIMIT_T, ObserverParams, ObserverState

__all__ = ["at_joint_limit"]


@subkernel
def at_joint_limit(P: ObserverParams, S: ObserverState, t: float, q: np.ndarray) -> bool:
    """True if the sample at t [s] with configuration q (nq,) is held: a coordinate at or
    beyond its limit less the margin, now or within ``limit_hold`` before t."""
    for i in range(P.lim_lo.shape[0]):  # none when the hold is off
        if q[i] <= P.lim_lo[i] or q[i] >= P.lim_hi[i]:
            S.scal[LIMIT_T] = t
            return True
    return t - S.scal[LIMIT_T] < P.limit_hold
