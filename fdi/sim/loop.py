"""One control period of the closed loop: sense, diagnose, act, and record.

``control_step`` is everything between the model terms at the measured state and the
plant's integration over the period, so the compiled engine and the reference engine
(``fdi.sim.compiled_engine``, ``fdi.sim.pinocchio_engine``) share it and differ only in
who computes the terms and integrates the plant: the compiled rigid-body kernel or
Pinocchio.

Each period k, at t = k dt (``sample_time``):
1. sense: the interaction force on the true state (or what the plant's own F/T sensor
   read, ``LoopParams.sensed``), the sensor's reading (noise, fault);
2. diagnose: every observer takes this sample (observer 0 is the active one, the others
   are passive: they are computed and recorded, never acted on), and the momentum
   observer, when configured, tells a sensor fault from a contact;
3. act: the reference, the accommodation policy (with the momentum observer, only once it
   declared a sensor fault), the controller's torque;
4. diagnostics the loop itself does not need: the impedance error against the true
   force (its own filter, fed f_true), the metrics, the recorded row.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..control.accommodation import AccommodationParams, accommodate
from ..control.controller import SINGULAR, ControllerParams, ControllerState, controller_step
from ..control.trajectory import reference
from ..core import series as S_
from ..core.clock import time_of
from ..core.jit import kernel, subkernel
from ..model.rigid_body import Terms
from ..observers.discrimination import SENSOR_FAULT
from ..observers.momentum_kernel import momentum_step
from ..observers.momentum_params import (
    CONFIRMED,
    HELD,
    INSTANT,
    RATIO,
    MomentumParams,
    MomentumState,
)
from ..observers.pi_kernel import observer_step
from ..observers.pi_params import (
    ADAPTING,
    ALARM,
    AT_LIMIT,
    DEAD_ZONE,
    RESIDUAL,
    THRESHOLD,
    ObserverParams,
    ObserverState,
)
from ..world.faults import fault_reading
from ..world.interaction import interaction_force
from .metrics import MetricsParams, metrics_step

__all__ = ["LoopParams", "LoopState", "control_step", "sample_time"]


class LoopParams(NamedTuple):
    """Everything fixed about one run, as the kernels read it."""

    dt: float  # control period [s]
    rate: float  # 1 / dt when that is a whole number of hertz, else 0 (see sample_time)
    steps: int  # samples: t = 0, dt, ..., (steps - 1) dt
    faulty: bool  # the sensor fault is injected
    force_code: int  # interaction kind and parameters
    force_p: np.ndarray
    force_state: bool  # the interaction reads the end-effector state
    sensed: bool  # the engine's plant wrote f_true (its F/T sensor): not computed here
    fault_code: int  # fault kind and parameters
    fault_p: np.ndarray
    traj_code: int  # trajectory kind and parameters
    traj_p: np.ndarray
    force_noise_std: np.ndarray  # (m,) [N]
    velocity_noise_std: np.ndarray  # (n,) [rad/s]
    observers: tuple[ObserverParams, ...]  # the active one first
    momentum: MomentumParams  # the momentum observer and the contact diagnosis
    ctrl: ControllerParams
    accommodation: AccommodationParams
    metrics: MetricsParams
    true_Ad: np.ndarray  # (2m, 2m) the impedance filter of the diagnostics (f_true)
    true_Bz: np.ndarray  # (2m, m)
    col: np.ndarray  # (len(SERIES),) int64 first column of each series in a record row


class LoopState(NamedTuple):
    """Everything that changes during a run (besides the plant's q, v), and scratch."""

    observers: tuple[ObserverState, ...]
    momentum: MomentumState
    ctrl: ControllerState
    fault_held: np.ndarray  # (m + 1,) the stuck fault's value
    accommodation: np.ndarray  # the accommodation policy's state
    w_used: np.ndarray  # (m,) the estimate subtracted this period
    z_true: np.ndarray  # (2m,) the diagnostics' impedance filter
    z_next: np.ndarray  # (2m,)
    acc: np.ndarray  # metrics accumulator
    tau_prev: np.ndarray  # (n,) the torque applied over the period that just ended
    f_true: np.ndarray  # (m,) scratch from here on
    f_sensor: np.ndarray  # (m,)
    f_meas: np.ndarray  # (m,)
    f_filter: np.ndarray  # (m,)
    f_ff: np.ndarray  # (m,)
    fault_true: np.ndarray  # (m,)
    dp_true: np.ndarray  # (m,)
    xi_true: np.ndarray  # (m,)
    pd: np.ndarray  # (m,)
    dpd: np.ndarray  # (m,)
    ddpd: np.ndarray  # (m,)
    Rd: np.ndarray  # (3, 3)


@subkernel
def sample_time(P: LoopParams, k: int) -> float:
    """The time of sample k of the run P [s]."""
    return time_of(k, P.dt, P.rate)


@kernel
def control_step(
    P: LoopParams,
    S: LoopState,
    T: Terms,
    k: int,
    q: np.ndarray,
    v: np.ndarray,
    v_meas: np.ndarray,
    dq: np.ndarray,
    dq_posture: np.ndarray,
    force_noise: np.ndarray,
    fault_noise: np.ndarray,
    rec: np.ndarray,
) -> None:
    """Sample k: leaves the torque for the coming period in S.ctrl.tau.

    T: model terms at the measured state (q, v_meas); q, v: the plant's state; dq: the
    tangent from the previous sample's q (ignored at k = 0); dq_posture: the tangent from q
    to the null-space posture; force_noise, fault_noise (steps or 0, m): standard normals;
    rec (steps or 0, columns): the recording, row k written when it has rows.
    """
    dt = P.dt
    t = sample_time(P, k)
    m = S.f_true.shape[0]
    n = v.shape[0]
    J = T.J
    # 1. sense: the interaction force on the true state, and what the sensor reads
    if not P.sensed:  # else the plant's own F/T sensor wrote it (the MuJoCo engine)
        if P.force_state:
            for i in range(m):
                s = 0.0
                for j in range(n):
                    s += J[i, j] * v[j]
                S.dp_true[i] = s
        interaction_force(P.force_code, P.force_p, t, T.p, S.dp_true, S.f_true)
    noisy = force_noise.shape[0] > 0
    for i in range(m):
        S.f_sensor[i] = S.f_true[i] + (P.force_noise_std[i] * force_noise[k, i] if noisy else 0.0)
    if P.faulty:
        fault_reading(
            P.fault_code, P.fault_p, S.fault_held, t, dt, S.f_sensor, fault_noise, k, S.f_meas
        )
    else:
        for i in range(m):
            S.f_meas[i] = S.f_sensor[i]
    for i in range(m):
        S.fault_true[i] = S.f_meas[i] - S.f_sensor[i]
    # 2. diagnose; the period is the difference of the sample times, as a logged run's would
    # be, so that replaying the recorded samples reproduces the observer bit for bit
    period = t - sample_time(P, k - 1)
    # the momentum observer first: the PI estimate learns only from a sample that a sensor
    # fault explains (an accepted jump of the reading explains the whole residual), and only
    # a sensor fault it confirmed (held) is accommodated: nothing learned from a contact
    may_adapt, allowed = True, True
    mo = S.momentum
    if P.momentum.enabled:
        momentum_step(P.momentum, mo, T, t, period, v_meas, S.tau_prev, S.f_meas, k == 0)
        may_adapt = mo.scal[INSTANT] == SENSOR_FAULT
        allowed = mo.scal[CONFIRMED] != 0.0
    for o in range(len(P.observers)):
        observer_step(
            P.observers[o],
            S.observers[o],
            T,
            t,
            period,
            q,
            dq,
            v_meas,
            S.tau_prev,
            S.f_meas,
            k > 0,
            may_adapt,
        )
    active = S.observers[0]
    alarm = active.scal[ALARM] != 0.0
    # 3. act
    reference(P.traj_code, P.traj_p, t, S.pd, S.dpd, S.ddpd, S.Rd)
    on = accommodate(
        P.accommodation,
        S.accommodation,
        t,
        alarm,
        active.w,
        S.f_meas,
        S.f_filter,
        S.f_ff,
        S.w_used,
        allowed,
    )
    C = S.ctrl
    controller_step(P.ctrl, C, T, S.pd, S.dpd, S.ddpd, S.Rd, v_meas, dq_posture, S.f_filter, S.f_ff)
    # 4. diagnostics: the impedance error a person at the end effector feels (true force)
    for i in range(m):
        S.xi_true[i] = C.error[i] - S.z_true[i]
    for i in range(2 * m):
        s = 0.0
        for j in range(2 * m):
            s += P.true_Ad[i, j] * S.z_true[j]
        for j in range(m):
            s += P.true_Bz[i, j] * S.f_true[j]
        S.z_next[i] = s
    for i in range(2 * m):
        S.z_true[i] = S.z_next[i]
    out = active.out
    singular = C.flags[SINGULAR] != 0.0
    metrics_step(
        P.metrics,
        S.acc,
        k,
        t,
        out[RESIDUAL],
        out[THRESHOLD],
        active.w,
        S.fault_true,
        S.xi_true,
        singular,
        C.tau,
        q,
        S.f_true,
        dt,
    )
    if rec.shape[0] > 0:
        c = P.col
        row = rec[k]
        row[c[S_.T]] = t
        row[c[S_.RESIDUAL]] = out[RESIDUAL]
        row[c[S_.THRESHOLD]] = out[THRESHOLD]
        row[c[S_.DEAD_ZONE]] = out[DEAD_ZONE]
        row[c[S_.ALARM]] = 1.0 if alarm else 0.0
        row[c[S_.EXCEED]] = 1.0 if out[RESIDUAL] > out[THRESHOLD] else 0.0
        row[c[S_.ADAPTING]] = out[ADAPTING]
        row[c[S_.AT_LIMIT]] = out[AT_LIMIT]
        row[c[S_.SINGULAR]] = 1.0 if singular else 0.0
        row[c[S_.ACCOMMODATING]] = 1.0 if on else 0.0
        row[c[S_.MOMENTUM_RATIO]] = mo.scal[RATIO]
        row[c[S_.DIAGNOSIS]] = mo.scal[HELD]
        for i in range(q.shape[0]):
            row[c[S_.Q] + i] = q[i]
        for i in range(n):
            row[c[S_.V] + i] = v[i]
            row[c[S_.V_MEAS] + i] = v_meas[i]
            row[c[S_.TAU] + i] = C.tau[i]
            row[c[S_.MOMENTUM_RESIDUAL] + i] = mo.r[i]
        for i in range(m):
            row[c[S_.P] + i] = T.p[i]
            row[c[S_.P_D] + i] = S.pd[i]
            row[c[S_.F_TRUE] + i] = S.f_true[i]
            row[c[S_.F_MEAS] + i] = S.f_meas[i]
            row[c[S_.FAULT_TRUE] + i] = S.fault_true[i]
            row[c[S_.W] + i] = active.w[i]
            row[c[S_.W_USED] + i] = S.w_used[i]
            row[c[S_.XI] + i] = C.xi[i]
            row[c[S_.XI_TRUE] + i] = S.xi_true[i]
            row[c[S_.TASK_ERROR] + i] = C.error[i]
    for i in range(n):
        S.tau_prev[i] = C.tau[i]
