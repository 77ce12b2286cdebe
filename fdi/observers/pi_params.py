"""The PI fault observer's records: its config (``ObserverConfig``, with the declared
``Uncertainty`` and its policies; read from YAML by ``fdi.observers.pi_config``), what is
fixed about one observer as the kernel reads it (``ObserverParams``), what changes
(``ObserverState``, with the kernel's scratch), and the layout of their small arrays. The
step itself is ``fdi.observers.pi_kernel``."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.frozen import record
from ..core.jit import kernel

if TYPE_CHECKING:
    from .projection import Projection
    from .thresholds import Threshold

__all__ = [
    "ACKED",
    "ADAPTING",
    "ALARM",
    "AT_LIMIT",
    "DEAD_ZONE",
    "DET_TIME",
    "OVER",
    "RESIDUAL",
    "THRESHOLD",
    "AlarmPolicy",
    "GainDesign",
    "LimitPolicy",
    "ObserverConfig",
    "ObserverParams",
    "ObserverState",
    "StreamPolicy",
    "Uncertainty",
    "new_observer_state",
    "observer_params",
    "reset_observer_state",
    "resync_observer_state",
]


@record
class Uncertainty:
    """What the observer is told about what its model and sensors do not know (the eta-bar
    of Eq. 4), and how fast the person's force can change.

    torque_bound: unknown joint torques, (n,) [N m]; force_bound: force-sensor noise
    amplitude, (m,) [N]; mass_error: relative mass and inertia error (< 1); force_rate: the
    largest rate of change of the interaction force, (m,) [N/s]; velocity_noise: the
    amplitude of the joint-velocity noise, (n,) [rad/s] (docs/paper.md, "The sampled-data
    bound").
    """

    torque_bound: np.ndarray  # (n,)
    force_bound: np.ndarray  # (m,)
    mass_error: float
    force_rate: np.ndarray  # (m,)
    velocity_noise: np.ndarray  # (n,)


@record
class AlarmPolicy:
    """When the detection test becomes an alarm. persistence: samples in a row over the
    threshold before the alarm latches (1: the first crossing)."""

    persistence: int = 1


@record
class StreamPolicy:
    """How the streaming observer treats a real sensor's samples (fdi.FaultObserver).

    max_gap: a period longer than this [s] (dropped samples, a paused loop) is not
    integrated: the observer re-synchronises on the next sample, keeping its estimate and
    alarm; invalid_limit: this many invalid samples in a row lower the sensor-health flag,
    until ``acknowledge`` or ``reset``; plausibility: a speed or torque beyond this many
    times the URDF's velocity or effort limit makes a sample invalid, and so does a force
    beyond max_force [N, N m] on a task axis (``fdi.observers.samples``).
    """

    max_gap: float = 0.01
    invalid_limit: int = 10
    plausibility: float = 10.0
    max_force: float = 1.0e5


@record
class LimitPolicy:
    """What the observer does at a joint's position limit (docs/model.md, "Joint limits").

    The stop's reaction is a joint torque the model does not have; J^T w would explain it
    as a force at the wrist. So a sample with a joint within ``margin`` [rad or m] of a
    URDF limit, or past it, and the ``hold`` [s] after the last such sample (the residual's
    decay, about 5 / min lambda), is excluded from adaptation and from the detection test,
    and flagged (``at_limit``). enabled: off by default, as measured (docs/model.md,
    "Joint limits"): with the momentum observer on, the reaction is mostly not taken for
    a sensor fault anyway, and holding freezes an estimate that had not converged.
    """

    enabled: bool = False
    margin: float = 0.01
    hold: float = 0.02


@record
class GainDesign:
    """How Lambda and Gamma were designed (``fdi.observers.gains``), so that a run from another
    posture designs them again there. None: the config gives that matrix itself.

    lambda_minimum: the smallest lambda_i [1/s]; time_constant: of the fault estimate
    [s]; regularization: rho of design_gamma.
    """

    lambda_minimum: float | None = None
    time_constant: float | None = None
    regularization: float = 0.05


@record
class ObserverConfig:
    """The PI fault observer, Eqs. (13), (16)-(18).

    Lambda: diagonal of Lambda, (2n,) [1/s]; Gamma: learning rate, (m, m).
    dead_zone: the threshold epsilon(t) of Eq. (18); detection: the alarm's threshold.
    gate: 'detection' (w adapts only after the alarm latched) or 'none' (the paper's).
    projection: the compact fault set U of Eq. (13).
    isolation: |w_i| above this [N] after the alarm marks axis i faulty.
    detection_start: the alarm is armed from this time on [s] (the paper's T).
    force_hold: how the force reading is taken over a period: 'zero_order' (the reading at
    the period's start) or 'first_order' (the mean of the readings at its two ends).
    stream: gaps and invalid samples of a real sensor (the simulator's samples have none).
    limits: the samples at a joint's position limit.
    """

    Lambda: np.ndarray  # (2n,)
    Gamma: np.ndarray  # (m, m)
    dead_zone: Threshold
    detection: Threshold
    uncertainty: Uncertainty
    gate: str
    projection: Projection
    isolation: float
    detection_start: float
    force_hold: str
    alarm: AlarmPolicy
    design: GainDesign = GainDesign()
    stream: StreamPolicy = StreamPolicy()
    limits: LimitPolicy = LimitPolicy()


# scalars of ObserverState.scal
# ACKED: an alarm was acknowledged since the last reset; from then on the estimate adapts
# with the gate open and is itself evidence of a fault still present (``acknowledge``);
# LIMIT_T: the time of the last sample at a joint limit [s]
HAS_PREV, HAS_ACC, ALARM, DET_TIME, OVER, DT_COEF, PHI_MIN, PSI_MIN, ACKED, LIMIT_T = range(10)
# rows of ObserverState.coef, each (2n,): the discrete coefficients at the period dt
PHI, PSI, INT_D, RAMP_L, RAMP_K = range(5)
# entries of ObserverState.out
# AT_LIMIT: the sample was held for a joint limit (``LimitPolicy``)
RESIDUAL, THRESHOLD, DEAD_ZONE, ADAPTING, AT_LIMIT = range(5)


class ObserverParams(NamedTuple):
    """Everything fixed about one observer, as the kernel reads it."""

    lam: np.ndarray  # (2n,) diagonal of Lambda [1/s]
    gamma: np.ndarray  # (m, m) learning rate
    tau_bar: np.ndarray  # (n,) declared torque bound / (1 - mass_error) [N m]
    f_bar: np.ndarray  # (m,) declared force-sensor noise bound [N]
    model_gain: float  # mass_error / (1 - mass_error)
    f_rate: np.ndarray  # (m,) declared bound of the interaction force's rate [N/s]
    v_noise: np.ndarray  # (n,) declared joint-velocity noise bound [rad/s]
    damping: np.ndarray  # (n,) viscous friction F of the model [N m s/rad]
    dz_code: int  # dead-zone threshold kind and parameters
    dz_p: np.ndarray
    det_code: int  # detection threshold kind and parameters
    det_p: np.ndarray
    proj_code: int  # fault set kind and parameters
    proj_p: np.ndarray
    gated: bool  # w adapts only once the alarm latched
    isolation: float  # [N]
    detection_start: float  # [s]
    first_order_force: bool  # the force over a period is the mean of its end readings
    persistence: int  # samples in a row over the threshold that latch the alarm
    uses_bound: bool  # some threshold is built from the declared uncertainty
    lim_lo: np.ndarray  # (nq,) a coordinate at or below this is at its limit; -inf: none
    lim_hi: np.ndarray  # (nq,) at or above this; both (0,) when the hold is off
    limit_hold: float  # [s] held after the last sample at a limit


class ObserverState(NamedTuple):
    """Everything that changes, plus the kernel's scratch; one per observer."""

    w: np.ndarray  # (m,) fault estimate [N]
    e: np.ndarray  # (2n,) estimation error x - xhat: position part, then velocity part
    eps_dz: np.ndarray  # (2n,) dead-zone threshold filter
    eps_det: np.ndarray  # (2n,) detection threshold filter
    direct: np.ndarray  # (2n,) the part of the bound that enters e without the filter
    isolated: np.ndarray  # (m,) 1.0 on axes marked faulty
    v_prev: np.ndarray  # (n,) velocity at the period's start
    f_prev: np.ndarray  # (m,) force reading at the period's start
    Minv_prev: np.ndarray  # (n, n) model terms at the period's start
    J_prev: np.ndarray  # (m, n)
    bias_prev: np.ndarray  # (n,)
    fric_prev: np.ndarray  # (n,)
    acc_prev: np.ndarray  # (n,) the model acceleration over the previous period
    coef: np.ndarray  # (5, 2n) PHI, PSI, INT_D, RAMP_L, RAMP_K at the period DT_COEF
    scal: np.ndarray  # (10,) HAS_PREV, HAS_ACC, ALARM, DET_TIME, OVER, DT_COEF, PHI_MIN,
    # PSI_MIN, ACKED, LIMIT_T
    out: np.ndarray  # (5,) RESIDUAL, THRESHOLD, DEAD_ZONE, ADAPTING, AT_LIMIT of the last step
    u: np.ndarray  # (n,) scratch from here on
    acc: np.ndarray  # (n,)
    d: np.ndarray  # (2n,) s_k - c_k
    int_e: np.ndarray  # (n,)
    eta: np.ndarray  # (2n,)
    JM: np.ndarray  # (m, n)
    GJM: np.ndarray  # (m, n)
    A: np.ndarray  # (m, m)
    rhs: np.ndarray  # (m,)
    dw: np.ndarray  # (m,)
    w_new: np.ndarray  # (m,)
    solve_work: np.ndarray  # (m, m + 1)
    step: np.ndarray  # (n,) the adaptation step's effect on e_v
    e_trial: np.ndarray  # (2n,)


def observer_params(
    cfg: ObserverConfig,
    n: int,
    m: int,
    damping: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
) -> ObserverParams:
    """The kernel's view of an observer config (fresh writable arrays: one array type);
    damping (n,): the model's viscous friction, through which velocity noise acts;
    limits: the URDF's position limits (nq,), (nq,), infinite where a joint has none
    (``Robot.limits``)."""
    unc = cfg.uncertainty
    delta = float(unc.mass_error)
    lo, hi = (np.array(x, dtype=float) for x in limits)
    if not cfg.limits.enabled:  # nothing to watch: the kernel's loop has no entry
        lo, hi = np.zeros(0), np.zeros(0)
    margin = cfg.limits.margin
    return ObserverParams(
        lam=np.array(cfg.Lambda, dtype=float),
        gamma=np.array(cfg.Gamma, dtype=float),
        tau_bar=np.array(unc.torque_bound, dtype=float) / (1.0 - delta),
        f_bar=np.array(unc.force_bound, dtype=float),
        model_gain=delta / (1.0 - delta),  # |1/s - 1| for s in [1 - delta, 1 + delta]
        f_rate=np.array(unc.force_rate, dtype=float),
        v_noise=np.array(unc.velocity_noise, dtype=float),
        damping=np.array(damping, dtype=float),
        dz_code=int(cfg.dead_zone.code),
        dz_p=np.array(cfg.dead_zone.params(), dtype=float),
        det_code=int(cfg.detection.code),
        det_p=np.array(cfg.detection.params(), dtype=float),
        proj_code=int(cfg.projection.code),
        proj_p=np.array(cfg.projection.params(), dtype=float),
        gated=cfg.gate == "detection",
        isolation=float(cfg.isolation),
        detection_start=float(cfg.detection_start),
        first_order_force=cfg.force_hold == "first_order",
        persistence=int(cfg.alarm.persistence),
        uses_bound=bool(cfg.dead_zone.uses_bound or cfg.detection.uses_bound),
        lim_lo=lo + margin,
        lim_hi=hi - margin,
        limit_hold=float(cfg.limits.hold),
    )


def new_observer_state(n: int, m: int) -> ObserverState:
    z = np.zeros
    state = ObserverState(
        w=z(m),
        e=z(2 * n),
        eps_dz=z(2 * n),
        eps_det=z(2 * n),
        direct=z(2 * n),
        isolated=z(m),
        v_prev=z(n),
        f_prev=z(m),
        Minv_prev=z((n, n)),
        J_prev=z((m, n)),
        bias_prev=z(n),
        fric_prev=z(n),
        acc_prev=z(n),
        coef=z((5, 2 * n)),
        scal=z(10),
        out=z(5),
        u=z(n),
        acc=z(n),
        d=z(2 * n),
        int_e=z(n),
        eta=z(2 * n),
        JM=z((m, n)),
        GJM=z((m, n)),
        A=z((m, m)),
        rhs=z(m),
        dw=z(m),
        w_new=z(m),
        solve_work=z((m, m + 1)),
        step=z(n),
        e_trial=z(2 * n),
    )
    reset_observer_state(state)
    return state


def reset_observer_state(s: ObserverState) -> None:
    """Forget everything: the next update restarts with xhat = x and w = 0."""
    for a in (s.w, s.e, s.eps_dz, s.eps_det, s.direct, s.isolated, s.acc_prev, s.scal, s.out):
        a[...] = 0.0
    s.scal[DET_TIME] = np.nan
    s.scal[DT_COEF] = np.nan
    s.scal[LIMIT_T] = -np.inf


@kernel
def resync_observer_state(s: ObserverState) -> None:
    """After a gap in the samples: restart the estimation error and its thresholds from
    this sample (as at the start), keeping the estimate w, the alarm and the isolation.
    Compiled, so that the streaming step does it only once the sample proved valid."""
    for i in range(s.e.shape[0]):
        s.e[i] = 0.0
        s.eps_dz[i] = 0.0
        s.eps_det[i] = 0.0
        s.direct[i] = 0.0
    for i in range(s.acc_prev.shape[0]):
        s.acc_prev[i] = 0.0
    s.scal[HAS_PREV] = 0.0
    s.scal[HAS_ACC] = 0.0
    s.scal[OVER] = 0.0
