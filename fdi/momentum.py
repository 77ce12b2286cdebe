"""A generalized-momentum observer (De Luca): the joint torque that no model term explains,
and how much of it the wrist sensor does not account for.

With p = M(q) v, Eq. (1) gives dp/dt = tau + tau_ext - beta, beta = g + F v - C^T v, so
over one sampling period h (the torque held, the rest by the trapezoid)

    d_k = (p_k - p_{k-1}) / h - tau_{k-1} + (beta_k + beta_{k-1}) / 2

is the mean external torque on the joints. The wrist sensor accounts for -J^T f of it
(Eq. (1)'s sign), so e_k = d_k + (J_k^T f_k + J_{k-1}^T f_{k-1}) / 2 is what the sensor
does not explain: zero up to the model's uncertainty in a healthy arm, J^T b for a sensor
bias b, J_c^T F for a person pushing point c with F. The observer's output is e through
the first-order filter of the classical observer, r_k = r_{k-1} + a (e_k - r_{k-1}),
a = 1 - exp(-K h): its residual converges to the external torque with time constant 1/K.

The threshold is the sampled-data bound of the same terms, through the same filter: per
sample and joint, eps_i = tau_bar_i + mu (|dp_i| / h + |g_i| + |(C^T v)_i|)
+ sum_j |J_ji| rho_j h / 2 + F_i sigma_i (friction bound, mass error, the person's force
changing within the period, a velocity noise of amplitude sigma through F v), and
b_k = b_{k-1} + a (eps_k - b_{k-1}). The noise also enters p = M v, differenced: the filter
of differences telescopes, so it adds at most 2 a sum_j |M_ij| sigma_j / h to |r_i|, which is
added to b after the filter. The filter is positive, so |e_i| <=
eps_i on every sample gives |r_i| <= b_i: a healthy arm never crosses (1 + margin) b.
``fdi.discrimination`` splits the crossing residual into what a wrist-force error can
explain and what it cannot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ._jit import kernel
from ._record import record
from .discrimination import (
    AMBIGUOUS,
    CONTACT,
    NONE,
    SENSOR_FAULT,
    DiscriminationWork,
    discriminate,
    new_discrimination_work,
)
from .rigid_body import Terms

if TYPE_CHECKING:
    from .robot import Robot
    from .schema import Section

__all__ = [
    "DIAGNOSES",
    "MomentumConfig",
    "MomentumParams",
    "MomentumState",
    "momentum_params",
    "momentum_step",
    "new_momentum_state",
    "parse_momentum",
]

DIAGNOSES = ("none", "sensor_fault", "contact", "ambiguous")  # by code

# scalar state, by index
STARTED, ALARM, ALARM_TIME, LATCHED, LATCH_TIME, LATCH_LINK = 0, 1, 2, 3, 4, 5
STREAK_CODE, STREAK_START, STREAK_LINK, STREAK_LEN, INSTANT, RATIO = 6, 7, 8, 9, 10, 11
N_SCAL = 12


@record
class MomentumConfig:
    """The ``momentum_observer`` section. gain K [1/s]; margin: of the bound; hold [s]: a
    diagnosis is declared once the same one held this long; torque_bound (n,) [N m],
    mass_error, force_rate (m,) [N/s], velocity_noise (n,) [rad/s]: its own declared
    uncertainty (default: the PI observer's)."""

    gain: float
    margin: float
    hold: float
    torque_bound: np.ndarray
    mass_error: float
    force_rate: np.ndarray
    velocity_noise: np.ndarray | None = None  # (n,) [rad/s] amplitude; None: zero


class MomentumParams(NamedTuple):
    """The observer as its kernel reads it (enabled False: the paper's diagnosis)."""

    enabled: bool
    gain: float  # [1/s]
    margin: float
    hold: int  # samples
    torque_bound: np.ndarray  # (n,) [N m]
    mass_error: float
    force_rate: np.ndarray  # (m,) [N/s]
    velocity_noise: np.ndarray  # (n,) [rad/s]: the amplitude of the measured velocity's noise
    damping: np.ndarray  # (n,) viscous friction F of the model [N m s/rad]
    links: np.ndarray  # (L,) int64: the joints whose links a contact may touch


class MomentumState(NamedTuple):
    """What changes: the previous sample's terms, the residual r and bound b, the diagnosis."""

    p_prev: np.ndarray  # (n,) M v
    beta_prev: np.ndarray  # (n,)
    jtf_prev: np.ndarray  # (n,) J^T f_measured
    r: np.ndarray  # (n,) [N m] the residual
    b: np.ndarray  # (n,) [N m] its bound
    bf: np.ndarray  # (n,) [N m] the part of it through the filter
    p: np.ndarray  # (n,) scratch
    beta: np.ndarray  # (n,)
    jtf: np.ndarray  # (n,)
    scal: np.ndarray  # (N_SCAL,)
    work: DiscriminationWork


def parse_momentum(sec: Section, robot: Robot, default: tuple) -> MomentumConfig | None:
    """The ``momentum_observer`` section (absent: None). default: the PI observer's
    (torque_bound, mass_error, force_rate, velocity_noise)."""
    if sec.data is None or not sec.data:
        sec.done()
        return None
    n, m = robot.nv, robot.m
    unc = sec.section("uncertainty", required=False)
    tb, me, fr, vn = default
    cfg = MomentumConfig(
        gain=sec.number("gain", 100.0, positive=True),
        margin=sec.number("margin", 0.1, nonneg=True),
        hold=sec.number("hold", 0.02, nonneg=True),
        torque_bound=unc.vector("torque_bound", n, list(tb), nonneg=True),
        mass_error=unc.number("mass_error", float(me), nonneg=True),
        force_rate=unc.vector("force_rate", m, list(fr), nonneg=True),
        velocity_noise=unc.vector("velocity_noise", n, list(vn), nonneg=True),
    )
    unc.done()
    sec.done()
    return cfg


def contact_candidates(robot: Robot) -> np.ndarray:
    """The joints whose links a contact the sensor does not see may touch: those that
    carry the end effector, less the last (the sensor's own link, whose contacts beyond the
    sensor it measures)."""
    model = robot.model
    j = model.parents[model.frames[robot.frame_id].parentJoint]
    out = []
    while j > 0:
        out.append(j)
        j = model.parents[j]
    return np.array(out[::-1], dtype=np.int64)


def momentum_params(cfg: MomentumConfig | None, robot: Robot, dt: float) -> MomentumParams:
    n, m = robot.nv, robot.m
    if cfg is None:
        return MomentumParams(
            False,
            1.0,
            0.0,
            1,
            np.zeros(n),
            0.0,
            np.zeros(m),
            np.zeros(n),
            np.zeros(n),
            np.zeros(0, dtype=np.int64),
        )
    return MomentumParams(
        True,
        float(cfg.gain),
        float(cfg.margin),
        max(1, round(cfg.hold / dt)),
        np.array(cfg.torque_bound, dtype=float),
        float(cfg.mass_error),
        np.array(cfg.force_rate, dtype=float),
        np.zeros(n) if cfg.velocity_noise is None else np.array(cfg.velocity_noise, dtype=float),
        np.array(robot.damping, dtype=float),
        contact_candidates(robot),
    )


def new_momentum_state(n: int, m: int, links: int) -> MomentumState:
    z = np.zeros
    scal = z(N_SCAL)
    scal[ALARM_TIME] = scal[LATCH_TIME] = math.nan
    scal[LATCH_LINK] = -1.0
    return MomentumState(
        z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), z(n), scal, new_discrimination_work(n, m)
    )


@kernel
def momentum_step(
    P: MomentumParams,
    S: MomentumState,
    T: Terms,
    t: float,
    h: float,
    v: np.ndarray,
    tau_prev: np.ndarray,
    f: np.ndarray,
    first: bool,
) -> None:
    """Take the sample at t [s] after a period h [s]: T the model terms at the measured
    state, v (n,) the measured velocity, tau_prev (n,) the torque held over the period,
    f (m,) the sensor's reading."""
    n, m = v.shape[0], f.shape[0]
    M, J, sc = T.M, T.J, S.scal
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * v[j]
        S.p[i] = s
        S.beta[i] = T.g[i] + T.friction[i] - T.Ctv[i]
        s = 0.0
        for a in range(m):
            s += J[a, i] * f[a]
        S.jtf[i] = s
    if first or sc[STARTED] == 0.0:
        for i in range(n):
            S.r[i] = 0.0
            S.bf[i] = P.torque_bound[i] + P.mass_error * (abs(T.g[i]) + abs(T.Ctv[i]))
            S.b[i] = S.bf[i]
        sc[STARTED] = 1.0
    else:
        a = 1.0 - math.exp(-P.gain * h)
        ratio = 0.0
        for i in range(n):
            dp = S.p[i] - S.p_prev[i]
            e = dp / h - tau_prev[i] + 0.5 * (S.beta[i] + S.beta_prev[i])
            e += 0.5 * (S.jtf[i] + S.jtf_prev[i])
            eps = P.torque_bound[i] + P.mass_error * (abs(dp) / h + abs(T.g[i]) + abs(T.Ctv[i]))
            for k in range(m):
                eps += abs(J[k, i]) * P.force_rate[k] * 0.5 * h
            # a noise of amplitude sigma on v enters F v, and p = M v; the filter of its
            # differences telescopes: at most 2 a |M_i.| sigma / h on r, not through b's filter
            # (its effect on C^T v is of second order, left to the margin)
            eps += P.damping[i] * P.velocity_noise[i]
            noise = 0.0
            for j in range(n):
                noise += 2.0 * a * abs(M[i, j]) * P.velocity_noise[j] / h
            S.r[i] += a * (e - S.r[i])
            S.bf[i] += a * (eps - S.bf[i])
            S.b[i] = S.bf[i] + noise
            lim = (1.0 + P.margin) * S.b[i]
            if lim > 0.0:
                ratio = max(ratio, abs(S.r[i]) / lim)
            elif S.r[i] != 0.0:  # nothing declared on this joint, yet a residual
                ratio = math.inf
        sc[RATIO] = ratio
        if ratio > 1.0 and sc[ALARM] == 0.0:
            sc[ALARM], sc[ALARM_TIME] = 1.0, t
        code, link = NONE, -1
        if ratio > 1.0:
            code, link = discriminate(S.work, S.r, S.b, P.margin, J, T.Jj, P.links)
        sc[INSTANT] = float(code)
        if code == sc[STREAK_CODE] and (code != CONTACT or link == sc[STREAK_LINK]):
            sc[STREAK_LEN] += 1.0
        else:
            sc[STREAK_CODE], sc[STREAK_START], sc[STREAK_LINK] = float(code), t, float(link)
            sc[STREAK_LEN] = 1.0
        definite = code == SENSOR_FAULT or code == CONTACT
        if sc[LATCHED] == 0.0 and definite and sc[STREAK_LEN] >= P.hold:
            sc[LATCHED], sc[LATCH_TIME], sc[LATCH_LINK] = float(code), sc[STREAK_START], link
    for i in range(n):
        S.p_prev[i] = S.p[i]
        S.beta_prev[i] = S.beta[i]
        S.jtf_prev[i] = S.jtf[i]


def outcome(S: MomentumState, robot: Robot) -> tuple[str, float | None, str | None]:
    """The run's diagnosis, its time [s] and, for a contact, the most likely link: a
    declared one if any, else ambiguous once the residual crossed its bound, else none."""
    sc = S.scal
    code = int(sc[LATCHED])
    if code == 0 and sc[ALARM] != 0.0:
        return DIAGNOSES[AMBIGUOUS], float(sc[ALARM_TIME]), None
    if code == 0:
        return DIAGNOSES[NONE], None, None
    link = None
    if code == CONTACT and sc[LATCH_LINK] > 0:
        link = link_name(robot, int(sc[LATCH_LINK]))
    return DIAGNOSES[code], float(sc[LATCH_TIME]), link


def link_name(robot: Robot, joint: int) -> str:
    """The link a joint moves: the first body frame attached to it."""
    for fr in robot.model.frames:
        if fr.parentJoint == joint and fr.type.name == "BODY":
            return str(fr.name)
    return str(robot.model.names[joint])
