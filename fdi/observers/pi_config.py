"""The ``observer`` section of a config, read into an ``ObserverConfig``: Lambda and Gamma
given or designed at a posture (``fdi.observers.gains``), the declared uncertainty, the
thresholds, the fault set, the alarm and stream policies. Every error names its key.

``observer_alone`` reads the section for an observer without a simulation (a real arm's
loop, a log): its gains are designed at ``observer.posture`` (else ``initial.q``, else the
neutral configuration) and the period ``observer.period`` (else ``simulation.dt``, else
1 ms).
"""

from __future__ import annotations

import numpy as np

from ..core import bounds
from ..core.errors import ConfigError, DesignError
from ..core.schema import Section
from ..model.robot import Robot
from .gains import design_gamma, design_lambda, implied_time_constants
from .pi_params import (
    AlarmPolicy,
    GainDesign,
    LimitPolicy,
    ObserverConfig,
    StreamPolicy,
    Uncertainty,
)
from .projection import PROJECTIONS
from .thresholds import THRESHOLDS

__all__ = ["DEFAULT_PERIOD", "observer_alone", "observer_period", "parse_observer"]

DEFAULT_PERIOD = 1.0e-3  # [s] the period of an observer whose config gives none


def _gains(
    sec: Section, robot: Robot, q0: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, GainDesign]:
    """Lambda's diagonal (2n,) and Gamma (m, m), given or designed at the posture q0."""
    n, m = robot.nv, robot.m
    lam_min = None
    if isinstance(sec.raw("lambda"), dict):
        g = sec.section("lambda")
        lam_min = g.number("minimum", positive=True)
        g.done()
        lam = design_lambda(robot, q0, lam_min, dt)
    else:
        lam = np.diag(sec.matrix("lambda", 2 * n, diagonal=True)).copy()
    tau = None
    rho = 0.05
    if isinstance(sec.raw("gamma"), dict):
        g = sec.section("gamma")
        tau = g.number("time_constant", positive=True)
        rho = g.number("regularization", 0.05, nonneg=True)
        g.done()
        fastest = 1.0 / float(lam[n:].min())
        if tau < fastest:
            raise ConfigError(
                f"{g.key('time_constant')}: got {tau}, expected at least 1 / min(lambda_v) = "
                f"{fastest:.4g} s, so that the state error settles faster than the fault estimate"
            )
        try:
            gamma = design_gamma(robot, q0, lam[n:], tau, rho)
        except DesignError as exc:
            raise ConfigError(f"{sec.key('gamma')}: {exc}") from None
    else:
        gamma = sec.matrix("gamma", m)
    return lam, gamma, GainDesign(lam_min, tau, rho)


def parse_uncertainty(sec: Section, n: int, m: int) -> Uncertainty:
    """An ``uncertainty`` section for n joints and m task axes (every bound defaults to 0)."""
    unc = Uncertainty(
        torque_bound=sec.vector("torque_bound", n, 0.0, nonneg=True),
        force_bound=sec.vector("force_bound", m, 0.0, nonneg=True),
        mass_error=sec.number("mass_error", 0.0, nonneg=True),
        force_rate=sec.vector("force_rate", m, 0.0, nonneg=True),
        velocity_noise=sec.vector("velocity_noise", n, 0.0, nonneg=True),
    )
    if unc.mass_error >= 1.0:
        raise ConfigError(f"{sec.key('mass_error')}: got {unc.mass_error}, expected < 1")
    return unc


def parse_observer(sec: Section, robot: Robot, q0: np.ndarray, dt: float) -> ObserverConfig:
    """The ``observer`` section; q0 (nq,) and dt [s]: where and at what period gains that
    are designed (``{minimum: ...}``, ``{time_constant: ...}``) are designed."""
    dims = robot.dims
    n, m = robot.nv, robot.m
    lam, gamma, design = _gains(sec, robot, q0, dt)
    try:
        implied = implied_time_constants(robot, q0, lam[n:], gamma)
    except (np.linalg.LinAlgError, ValueError):
        implied = None  # an unobservable posture: the design reports it where it matters
    bounds.check_gains(lam, implied, dt)
    unc = sec.section("uncertainty", required=False)
    uncertainty = parse_uncertainty(unc, n, m)
    alarm = sec.section("alarm", required=False)
    stream = sec.section("stream", required=False)
    limits = sec.section("joint_limits", required=False)
    cfg = ObserverConfig(
        Lambda=lam,
        Gamma=gamma,
        dead_zone=THRESHOLDS.parse(sec.section("dead_zone"), dims),
        detection=THRESHOLDS.parse(sec.section("detection"), dims),
        uncertainty=uncertainty,
        gate=sec.choice("gate", ("detection", "none"), "detection"),
        projection=PROJECTIONS.parse(sec.section("projection"), dims),
        isolation=sec.number("isolation", 1.0, positive=True),
        detection_start=sec.number("detection_start", 0.0, nonneg=True),
        force_hold=sec.choice("force_hold", ("zero_order", "first_order"), "first_order"),
        alarm=AlarmPolicy(persistence=alarm.integer("persistence", 1, minimum=1)),
        design=design,
        stream=StreamPolicy(
            max_gap=stream.number("max_gap", StreamPolicy.max_gap, positive=True),
            invalid_limit=stream.integer("invalid_limit", StreamPolicy.invalid_limit, minimum=1),
            plausibility=stream.number("plausibility", StreamPolicy.plausibility, positive=True),
            max_force=stream.number("max_force", StreamPolicy.max_force, positive=True),
        ),
        limits=LimitPolicy(
            enabled=limits.boolean("enabled", LimitPolicy.enabled),
            margin=limits.number("margin", LimitPolicy.margin, nonneg=True),
            hold=limits.number("hold", LimitPolicy.hold, nonneg=True),
        ),
    )
    for s in (unc, alarm, stream, limits, sec):
        s.done()
    return cfg


def observer_alone(top: Section, robot: Robot) -> ObserverConfig:
    """The ``observer`` section of the config ``top`` for an observer without a simulation
    (see the module's docstring for where its gains are designed)."""
    data = top.data
    obs = dict(top.raw("observer") or {})
    posture = obs.pop("posture", (data.get("initial") or {}).get("q"))
    obs.pop("period", None)
    extra = Section({"posture": posture}, "observer", top.base)
    q0 = robot.neutral()
    if posture is not None:
        q0 = robot.integrate(robot.neutral(), extra.vector("posture", robot.nv, broadcast=False))
    dt = observer_period(top)
    return parse_observer(Section(obs, "observer", top.base), robot, q0, dt)


def observer_period(top: Section) -> float:
    """The control period [s] of an observer without a simulation: ``observer.period``,
    else ``simulation.dt``, else 1 ms."""
    obs = top.raw("observer") or {}
    period = obs.get("period", (top.data.get("simulation") or {}).get("dt", DEFAULT_PERIOD))
    return Section({"period": period}, "observer", top.base).number("period", positive=True)
