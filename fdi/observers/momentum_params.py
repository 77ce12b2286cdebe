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
``fdi.observers.discrimination`` splits the crossing residual into what a wrist-force error can
explain and what it cannot.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..core.frozen import record
from .discrimination import (
    AMBIGUOUS,
    CONTACT,
    NONE,
    DiscriminationWork,
    new_discrimination_work,
)
from .pi_params import Uncertainty

if TYPE_CHECKING:
    from ..core.schema import Section
    from ..model.robot import Robot

__all__ = [
    "DIAGNOSES",
    "MomentumConfig",
    "MomentumParams",
    "MomentumState",
    "momentum_params",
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
    diagnosis is declared once the same one held this long; uncertainty: its own declared
    uncertainty, the PI observer's record (by default the PI observer's own values); its
    bound reads the torque bound, the mass error, the force rate and the velocity noise."""

    gain: float
    margin: float
    hold: float
    uncertainty: Uncertainty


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


def parse_momentum(sec: Section, robot: Robot, default: Uncertainty) -> MomentumConfig | None:
    """The ``momentum_observer`` section (absent: None); default: the PI observer's declared
    uncertainty, which the section's own ``uncertainty`` keys override."""
    if sec.data is None or not sec.data:
        sec.done()
        return None
    n, m = robot.nv, robot.m
    unc = sec.section("uncertainty", required=False)
    cfg = MomentumConfig(
        gain=sec.number("gain", 100.0, positive=True),
        margin=sec.number("margin", 0.1, nonneg=True),
        hold=sec.number("hold", 0.02, nonneg=True),
        uncertainty=dataclasses.replace(
            default,
            torque_bound=unc.vector("torque_bound", n, default.torque_bound.tolist(), nonneg=True),
            mass_error=unc.number("mass_error", float(default.mass_error), nonneg=True),
            force_rate=unc.vector("force_rate", m, default.force_rate.tolist(), nonneg=True),
            velocity_noise=unc.vector(
                "velocity_noise", n, default.velocity_noise.tolist(), nonneg=True
            ),
        ),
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
    u = cfg.uncertainty
    return MomentumParams(
        True,
        float(cfg.gain),
        float(cfg.margin),
        max(1, round(cfg.hold / dt)),
        np.array(u.torque_bound, dtype=float),
        float(u.mass_error),
        np.array(u.force_rate, dtype=float),
        np.array(u.velocity_noise, dtype=float),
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
