"""What a run may ask for: the bounds past which a config is refused before anything is
allocated or simulated, because the run could not show what it claims, or could not be
held in memory. Each bound is a constant here, and docs/reliability.md lists them.

The bounds are wide: every shipped config and campaign sits far inside them; they catch a
typo (``dt: 1e-300``, ``gamma: 1e300``), not a design choice.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError

__all__ = [
    "DT_RANGE",
    "MASS_SCALE_RANGE",
    "MAX_LAMBDA_DT",
    "MAX_RECORD_BYTES",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "MIN_GAMMA_TIME_CONSTANT",
    "check_gains",
    "check_horizon",
    "check_mass_scale",
    "check_substeps",
    "onset_warning",
]

DT_RANGE = (1.0e-6, 0.1)  # the control period [s]: 1 MHz to 10 Hz
MAX_STEPS = 100_000_000  # samples of one run: 27.8 h at 1 kHz
MAX_RECORD_BYTES = 4 * 2**30  # the recorded series of one scenario [bytes]
MAX_SUBSTEPS = 1000  # RK4 substeps per period; a joint that needs more is locked instead
MASS_SCALE_RANGE = (0.1, 10.0)  # the true arm's masses against the model's
MAX_LAMBDA_DT = 100.0  # lambda_i dt: beyond, e^(-lambda dt) < 4e-44 and e forgets within a period
MIN_GAMMA_TIME_CONSTANT = 0.01  # the estimate's fastest time constant, in periods


def check_horizon(dt: float, horizon: float, columns: int) -> int:
    """The number of samples of a run of ``horizon`` [s] at ``dt`` [s], each of ``columns``
    recorded values, once it is known to fit; ConfigError naming the key otherwise."""
    lo, hi = DT_RANGE
    if not lo <= dt <= hi:
        raise ConfigError(
            f"simulation.dt: got {dt!r} s, expected a control period in [{lo}, {hi}] s"
        )
    steps = horizon / dt + 1.0
    if steps > MAX_STEPS:
        raise ConfigError(
            f"simulation.horizon: {horizon!r} s at dt = {dt!r} s is {steps:.3g} samples, expected "
            f"at most {MAX_STEPS} (a horizon of at most {MAX_STEPS * dt:.6g} s)"
        )
    size = steps * columns * 8.0
    if size > MAX_RECORD_BYTES:
        raise ConfigError(
            f"simulation.horizon: {horizon!r} s at dt = {dt!r} s records {size / 2**30:.3g} GiB "
            f"per scenario, expected at most {MAX_RECORD_BYTES / 2**30:.0f} GiB (a horizon of "
            f"at most {MAX_RECORD_BYTES / (8.0 * columns) * dt:.6g} s)"
        )
    return int(steps)


def check_substeps(substeps: int, key: str = "plant.substeps") -> None:
    if substeps > MAX_SUBSTEPS:
        raise ConfigError(
            f"{key}: got {substeps}, expected at most {MAX_SUBSTEPS} RK4 substeps per period; a "
            "joint that needs more is too stiff for this period: lock it or shorten dt"
        )


def check_mass_scale(scale: float) -> None:
    lo, hi = MASS_SCALE_RANGE
    if not lo <= scale <= hi:
        raise ConfigError(
            f"plant.mass_scale: got {scale!r}, expected a factor in [{lo}, {hi}] on the model's "
            "masses (a model further off than that is not a model of this arm)"
        )


def onset_warning(onset: float, horizon: float) -> str | None:
    """What to say when the fault begins at or after the end of the run (a short healthy
    run is a use, so this is a warning, not a refusal)."""
    if onset < horizon:
        return None
    return (
        f"fault.onset: {onset!r} s is not before simulation.horizon = {horizon!r} s; the "
        "fault and accommodated scenarios have no fault"
    )


def check_gains(lam: np.ndarray, time_constants: np.ndarray | None, dt: float) -> None:
    """lam (2n,) [1/s]; time_constants: the estimate's (``gains.implied_time_constants``)
    at the initial posture [s], or None where they cannot be computed."""
    worst = float(np.max(lam))
    if worst * dt > MAX_LAMBDA_DT:
        raise ConfigError(
            f"observer.lambda: {worst!r} 1/s at dt = {dt!r} s is lambda dt = {worst * dt:.3g}, "
            f"expected at most {MAX_LAMBDA_DT:g}: the estimation error would forget everything "
            "within a period"
        )
    if time_constants is None or not len(time_constants):
        return
    fastest = float(np.min(time_constants))
    if np.isfinite(fastest) and fastest <= 0:
        raise ConfigError(
            "observer.gamma: the fault estimate would not converge at the initial posture "
            "(Gamma S has an eigenvalue whose real part is not positive); expected a positive "
            "definite gamma"
        )
    if not np.isfinite(fastest) or fastest < MIN_GAMMA_TIME_CONSTANT * dt:
        raise ConfigError(
            f"observer.gamma: the fault estimate's fastest time constant is {fastest:.3g} s at "
            f"the initial posture, expected at least {MIN_GAMMA_TIME_CONSTANT:g} of a period "
            f"({MIN_GAMMA_TIME_CONSTANT * dt:.3g} s); a gain this large only amplifies noise "
            "(observer.gamma: {time_constant: ...} designs one)"
        )
