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
``fdi.observers.discrimination`` tests which hypotheses explain a crossing residual, and
``fdi.observers.momentum_kernel`` decides, on the evidence of the reading itself
(docs/contact.md, "The method").
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..core.errors import ConfigError
from ..core.frozen import record
from .declarations import (
    DeclarationParams,
    DeclarationState,
    declaration_params,
    new_declaration_state,
)
from .discrimination import (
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
    "MomentumOutcome",
    "MomentumParams",
    "MomentumState",
    "contact_candidates",
    "contact_links",
    "first_held",
    "link_name",
    "momentum_params",
    "new_momentum_state",
    "outcome",
    "paper_outcome",
    "parse_momentum",
]

DIAGNOSES = ("none", "sensor_fault", "contact", "ambiguous")  # by code
MAX_CHANGES = 64  # changes of the diagnosis a run records (the count goes on past them)
FLOOR = 1.0e-9  # [N m] the residual of a model with no declared uncertainty (rounding)

# scalar state, by index
(
    STARTED,
    ALARM,
    ALARM_TIME,
    RATIO,
    INSTANT,
    HELD,
    STREAK_CODE,
    STREAK_START,
    STREAK_LEN,
    FIRST_CODE,
    FIRST_TIME,
    HAS_ANCHOR,
    HAS_CAND,
    CAND_AGE,
    N_CHANGES,
    OVER_COUNT,
    QUIET,
    CONFIRMED,
) = range(18)
N_SCAL = 18


@record
class MomentumConfig:
    """The ``momentum_observer`` section (``enabled: false``: none). gain K [1/s]; margin:
    of the bound; hold [s]: a change of the diagnosis holds once the new one held this
    long; uncertainty: its own
    declared uncertainty, the PI observer's record (by default the PI observer's own
    values): the torque bound, the mass error, the force rate, the F/T noise (which enters
    through the sensor's J^T f) and the velocity noise."""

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
    force_noise: np.ndarray  # (m,) [N]: the amplitude of the reading's noise
    velocity_noise: np.ndarray  # (n,) [rad/s]: the amplitude of the measured velocity's noise
    damping: np.ndarray  # (n,) viscous friction F of the model [N m s/rad]
    links: np.ndarray  # (L,) int64: the joints whose links a contact may touch
    candidate_samples: int  # how long a jump of the reading is judged before it is dropped
    declarations: DeclarationParams


class MomentumState(NamedTuple):
    """What changes: the previous sample's terms, the residual r and bound b, the evidence,
    the diagnosis and its episode, the declarations' checks."""

    p_prev: np.ndarray  # (n,) M v
    beta_prev: np.ndarray  # (n,)
    jtf_prev: np.ndarray  # (n,) J^T f_measured
    f_prev: np.ndarray  # (m,) the last reading
    r: np.ndarray  # (n,) [N m] the residual
    b: np.ndarray  # (n,) [N m] its bound
    bf: np.ndarray  # (n,) [N m] the part of it through the filter
    trap: np.ndarray  # (n,) [N m] a jump's own sampling error, through the filter
    delta_a: np.ndarray  # (m,) the accepted bias (the anchor) [N]
    ud_a: np.ndarray  # (m,) [N] how far the measured anchor may be off the bias
    pred_a: np.ndarray  # (n,) its torque J^T delta_a through the filter
    unc_a: np.ndarray  # (n,) the torque of its uncertainty, through the filter
    delta_c: np.ndarray  # (m,) the jump being judged (the candidate) [N]
    ud_c: np.ndarray  # (m,) [N]
    pred_c: np.ndarray  # (n,)
    unc_c: np.ndarray  # (n,)
    tol: np.ndarray  # (n,) scratch from here on
    base: np.ndarray  # (n,)
    acc: np.ndarray  # (n,) the model acceleration, for the declarations
    p: np.ndarray  # (n,)
    beta: np.ndarray  # (n,)
    jtf: np.ndarray  # (n,)
    consistent: np.ndarray  # (L,) the episode's samples over the bound each link explained
    felt: np.ndarray  # (n,) the episode's samples where each joint felt the push
    calm: np.ndarray  # (n,) [N m] the residual's largest value before the episode
    calm_run: np.ndarray  # (n,) [N m] the same, over the quiet stretch going on
    calm_tol: np.ndarray  # (n,) [N m] the residual's tolerance then (its largest)
    calm_tol_run: np.ndarray  # (n,)
    changes: np.ndarray  # (MAX_CHANGES, 2) the held diagnosis' changes: time [s], code
    scal: np.ndarray  # (N_SCAL,)
    work: DiscriminationWork
    declarations: DeclarationState


class MomentumOutcome(NamedTuple):
    """A run's diagnosis. diagnosis: the first the run held (``none`` if none) and time
    [s]; final: the one held at the end; changes: every change, (time [s], diagnosis);
    contact_link: the best link of the last episode of contact (None without one);
    contact_links: the links consistent with that episode, innermost first."""

    diagnosis: str
    time: float | None
    final: str
    changes: list[tuple[float, str]]
    contact_link: str | None
    contact_links: list[str]

    def summary_fields(self) -> dict[str, Any]:
        """The summary keys it fills, in the simulator's and the diagnoser's summary.json
        alike (docs/series.md)."""
        return {
            "diagnosis": self.diagnosis,
            "diagnosis_time": self.time,
            "diagnosis_final": self.final,
            "diagnosis_changes": [(float(t), str(d)) for t, d in self.changes],
            "contact_link": self.contact_link,
            "contact_links": list(self.contact_links),
        }


def parse_momentum(sec: Section, robot: Robot, default: Uncertainty) -> MomentumConfig | None:
    """The ``momentum_observer`` section: on by default (absent or empty: every default),
    None with ``enabled: false`` (the paper's diagnosis alone); default: the PI observer's
    declared uncertainty, which the section's own ``uncertainty`` keys override."""
    if not sec.boolean("enabled", True):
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
            force_bound=unc.vector("force_bound", m, default.force_bound.tolist(), nonneg=True),
            mass_error=unc.number("mass_error", float(default.mass_error), nonneg=True),
            force_rate=unc.vector("force_rate", m, default.force_rate.tolist(), nonneg=True),
            velocity_noise=unc.vector(
                "velocity_noise", n, default.velocity_noise.tolist(), nonneg=True
            ),
        ),
    )
    unc.done()
    sec.done()
    if not cfg.uncertainty.mass_error < 1.0:
        raise ConfigError(
            f"{unc.key('mass_error')}: got {cfg.uncertainty.mass_error}, expected < 1"
        )
    return cfg


def contact_candidates(robot: Robot) -> np.ndarray:
    """The joints whose links a contact the sensor does not see may touch: every joint that
    carries the end effector, the sensor's own included (a push on its link between the
    joint and the sensor is not measured), from the base out."""
    model = robot.model
    j = model.frames[robot.frame_id].parentJoint
    out = []
    while j > 0:
        out.append(j)
        j = model.parents[j]
    return np.array(out[::-1], dtype=np.int64)


def momentum_params(cfg: MomentumConfig | None, robot: Robot, dt: float) -> MomentumParams:
    n, m = robot.nv, robot.m
    if cfg is None:
        z = np.zeros
        return MomentumParams(
            False, 1.0, 0.0, 1, z(n), 0.0, z(m), z(m), z(n), z(n),
            np.zeros(0, dtype=np.int64), 1, declaration_params(z(m), z(m), z(n), 0.0, 0.0),
        )  # fmt: skip
    u = cfg.uncertainty
    # a jump is judged for five time constants of the filter, then dropped if undecided
    judge = max(1, math.ceil(5.0 / (float(cfg.gain) * dt)))
    return MomentumParams(
        True,
        float(cfg.gain),
        float(cfg.margin),
        max(1, round(cfg.hold / dt)),
        np.array(u.torque_bound, dtype=float),
        float(u.mass_error),
        np.array(u.force_rate, dtype=float),
        np.array(u.force_bound, dtype=float),
        np.array(u.velocity_noise, dtype=float),
        np.array(robot.damping, dtype=float),
        contact_candidates(robot),
        judge,
        declaration_params(
            u.force_rate,
            u.force_bound,
            u.velocity_noise,
            float(u.mass_error),
            float(cfg.margin),
            judge,
        ),
    )


def new_momentum_state(n: int, m: int, links: int) -> MomentumState:
    z = np.zeros
    scal = z(N_SCAL)
    scal[ALARM_TIME] = scal[FIRST_TIME] = scal[STREAK_START] = math.nan
    scal[QUIET] = 1e9
    return MomentumState(
        p_prev=z(n),
        beta_prev=z(n),
        jtf_prev=z(n),
        f_prev=z(m),
        r=z(n),
        b=z(n),
        bf=z(n),
        trap=z(n),
        delta_a=z(m),
        ud_a=z(m),
        pred_a=z(n),
        unc_a=z(n),
        delta_c=z(m),
        ud_c=z(m),
        pred_c=z(n),
        unc_c=z(n),
        tol=z(n),
        base=z(n),
        acc=z(n),
        p=z(n),
        beta=z(n),
        jtf=z(n),
        consistent=z(links),
        felt=z(n),
        calm=z(n),
        calm_run=z(n),
        calm_tol=z(n),
        calm_tol_run=z(n),
        changes=z((MAX_CHANGES, 2)),
        scal=scal,
        work=new_discrimination_work(n, m, links),
        declarations=new_declaration_state(n, m),
    )


def outcome(P: MomentumParams, S: MomentumState, robot: Robot) -> MomentumOutcome:
    """The run's diagnosis from the observer's state (see ``MomentumOutcome``)."""
    count = min(int(S.scal[N_CHANGES]), MAX_CHANGES)
    changes = [(float(S.changes[i, 0]), DIAGNOSES[int(S.changes[i, 1])]) for i in range(count)]
    link, links = contact_links(P, S, robot)
    return MomentumOutcome(*first_held(S), DIAGNOSES[int(S.scal[HELD])], changes, link, links)


def paper_outcome(detection_time: float | None) -> MomentumOutcome:
    """The paper's diagnosis, without a momentum observer: the PI observer's alarm, at
    detection_time [s] (None: it never latched), is a sensor fault."""
    if detection_time is None:
        return MomentumOutcome("none", None, "none", [], None, [])
    t = float(detection_time)
    return MomentumOutcome("sensor_fault", t, "sensor_fault", [(t, "sensor_fault")], None, [])


def first_held(S: MomentumState) -> tuple[str, float | None]:
    """The first diagnosis held and when it began [s] (None for ``none``)."""
    first = int(S.scal[FIRST_CODE])
    return DIAGNOSES[first], None if first == NONE else float(S.scal[FIRST_TIME])


def contact_links(
    P: MomentumParams, S: MomentumState, robot: Robot
) -> tuple[str | None, list[str]]:
    """The best link and the consistent ones of the last episode of contact, (None, [])
    if no contact was ever held: cheap then, so a streaming estimate may ask every sample."""
    held = S.scal[FIRST_CODE] == CONTACT
    for i in range(min(int(S.scal[N_CHANGES]), MAX_CHANGES)):  # a few changes at most
        held = held or S.changes[i, 1] == CONTACT
    return _best_link(P, S, robot) if held else (None, [])


CONSISTENT_SHARE = 0.9  # a link is consistent with an episode it explains this much of
FELT_SHARE = 0.5  # a joint feels a contact when its residual stands out in this much of it
FELT_CALM = 3.0  # a joint's residual stands out at this many times its calm level
# [rad/s] a joint this fast moves: its friction may be anything within its declared bound
# (a Coulomb law saturates within about 0.01 rad/s). Measured on Panda's contacts of
# benchmarks/contact_confusion.py: the exact link in 35 of 61 at 0.05 rad/s, 38 at 0.01,
# 41 at 0.002 and at 0.0005
FELT_MOVING = 2.0e-3


def _best_link(P: MomentumParams, S: MomentumState, robot: Robot) -> tuple[str | None, list]:
    """The links consistent with the last episode of contact (innermost first) and the best
    of them. A push on a link loads its own joint and the joints inward of it, none beyond:
    the best is the link of the outermost joint that felt the push (its residual stood out
    of its calm level before the episode, or of its bound), or the innermost consistent
    link beyond it when that one is not consistent; else the link that explained most of
    the episode. Naming the link is best effort: the diagnosis never depends on it."""
    over = S.scal[OVER_COUNT]
    if over <= 0 or not len(P.links):
        return None, []
    share = S.consistent / over
    joints = [int(j) for j in P.links]
    model = robot.model
    consistent = [j for j, s in zip(joints, share, strict=True) if s >= CONSISTENT_SHARE]
    felt = [j for j in joints if S.felt[model.joints[j].idx_v] / over >= FELT_SHARE]
    best = None
    if felt:
        beyond = [j for j in consistent if j >= felt[-1]]
        best = beyond[0] if beyond else None
    if best is None:
        best = consistent[0] if consistent else joints[int(np.argmax(share))]
    return link_name(robot, best), [link_name(robot, j) for j in consistent]


def link_name(robot: Robot, joint: int) -> str:
    """The link a joint moves: the first body frame attached to it."""
    for fr in robot.model.frames:
        if fr.parentJoint == joint and fr.type.name == "BODY":
            return str(fr.name)
    return str(robot.model.names[joint])
