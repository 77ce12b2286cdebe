"""What the streaming observers return at one sample: ``Estimate`` (the PI fault observer,
``fdi.observers.pi_observer.FaultObserver``) and ``ContactEstimate`` (the momentum
observer, ``fdi.observers.momentum_observer.ContactObserver``)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["ContactEstimate", "Estimate"]


class Estimate(NamedTuple):
    """The PI fault observer's outputs at one sample.

    t [s]; residual: ||e_x||; threshold: the detection threshold; dead_zone: epsilon(t) of
    Eq. (18); alarm: latched; detection_time [s] or None; isolated (m,) bool: task axes
    marked faulty; w (m,) [N]: the fault estimate; adapting: w moved this sample; valid:
    False when the sample was not finite and was skipped (the state is untouched); gap:
    the period before this sample was longer than ``stream.max_gap`` and the observer
    re-synchronised on it; sensor_ok: False once ``stream.invalid_limit`` samples in a row
    were invalid, until ``acknowledge``; at_limit: the sample was held for a joint at
    or near its position limit (``observer.joint_limits``): no adaptation, no count
    toward the alarm.
    """

    t: float
    residual: float
    threshold: float
    dead_zone: float
    alarm: bool
    detection_time: float | None
    isolated: np.ndarray  # (m,) bool
    w: np.ndarray  # (m,) [N]
    adapting: bool
    valid: bool = True
    gap: bool = False
    sensor_ok: bool = True
    at_limit: bool = False


class ContactEstimate(NamedTuple):
    """The momentum observer at one sample.

    t [s]; residual (n,) [N m]: external torque the sensor does not explain; bound (n,)
    [N m]; ratio: max_i |residual_i| / ((1 + margin) bound_i + a jump's sampling error);
    alarm: the ratio crossed 1 (latched) and alarm_time [s]; now: this sample's
    diagnosis; held: the diagnosis held now (a change holds once it lasted ``hold``);
    diagnosis, diagnosis_time: the first held and when it began; contact_link: the best
    link of the last contact (``fdi.observers.momentum_params.outcome``); may_adapt: a
    sensor fault explains this sample (an accepted jump of the reading explains the whole
    residual), so a ``FaultObserver`` may learn from it; accommodate: a sensor fault was
    confirmed (held), so its estimate may be subtracted;
    valid: False for a skipped sample; gap: the period before it was longer than
    ``stream.max_gap``, and the observer restarted its filters on it (keeping the
    evidence and the diagnosis); sensor_ok: False once ``stream.invalid_limit`` samples
    in a row were invalid, until ``acknowledge``."""

    t: float
    residual: np.ndarray
    bound: np.ndarray
    ratio: float
    alarm: bool
    alarm_time: float | None
    now: str
    held: str
    diagnosis: str
    diagnosis_time: float | None
    contact_link: str | None
    may_adapt: bool
    accommodate: bool
    valid: bool = True
    gap: bool = False
    sensor_ok: bool = True
