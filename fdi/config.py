"""The experiment as data: YAML read once, into the records of ``fdi.records``, strictly.

This module only turns YAML into records: the records live in ``fdi.records``, each kind
parses its own keys (``fdi.kinds``), the robot section is ``RobotSpec.parse``, and gain
design is ``fdi.gains``; here the key paths are added to their errors. Shapes are checked
against the arm: ``n`` is the robot's nv and ``m`` its task dimension, so reading a config
builds the robot model once. Every section and key is documented in docs/config.md.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from . import limits
from .contact import parse_contact
from .errors import ConfigError, DesignError, FdiError
from .faults import FAULTS
from .gains import design_gamma, design_lambda, implied_time_constants
from .interaction import INTERACTIONS
from .kinds import Dims
from .momentum import parse_momentum
from .potentials import POTENTIALS
from .projection import PROJECTIONS
from .records import (
    AccommodationConfig,
    AlarmPolicy,
    Config,
    ControllerConfig,
    GainDesign,
    ObserverConfig,
    OutputConfig,
    PlantConfig,
    SimulationConfig,
    StreamPolicy,
    Uncertainty,
)
from .robot import Robot
from .robot_spec import RobotSpec
from .schema import REQUIRED, Section
from .series import layout
from .thresholds import THRESHOLDS
from .trajectory import TRAJECTORIES
from .yamlio import read_yaml, read_yaml_file

__all__ = [
    "apply_override",
    "load_config",
    "parse_config",
    "parse_observer",
]


def _dims(robot: Robot) -> Dims:
    return Dims(robot.nv, robot.m, robot.nq, tuple(int(i) for i in robot.angular))


def _plant(sec: Section, n: int, m: int) -> PlantConfig:
    c = sec.section("coulomb", required=False)
    pos = c.vector("positive", n, 0.0, nonneg=True)
    plant = PlantConfig(
        coulomb_positive=pos,
        coulomb_negative=c.vector("negative", n, pos.tolist(), nonneg=True),
        coulomb_velocity=c.number("velocity", 0.01, positive=True),
        mass_scale=_mass_scale(sec),
        force_noise_std=sec.vector("force_noise_std", m, 0.0, nonneg=True),
        velocity_noise_std=sec.vector("velocity_noise_std", n, 0.0, nonneg=True),
        substeps=0 if sec.raw("substeps", 1) == "auto" else sec.integer("substeps", 1, minimum=1),
    )
    limits.check_substeps(plant.substeps, sec.key("substeps"))
    c.done()
    sec.done()
    return plant


def _mass_scale(sec: Section) -> float:
    scale = sec.number("mass_scale", 1.0, positive=True)
    limits.check_mass_scale(scale)
    return scale


def _controller(sec: Section, robot: Robot) -> ControllerConfig:
    n, m = robot.nv, robot.m
    imp = sec.section("impedance")
    sing = sec.section("singularity", required=False)
    null = sec.section("null_space", required=False)
    limit = sec.raw("torque_limit", None)
    potential = POTENTIALS.parse(
        sec.section("potential", required=False), _dims(robot), "quadratic"
    )
    cfg = ControllerConfig(
        Md=imp.matrix("inertia", m),
        Bd=imp.matrix("damping", m),
        Kd=imp.matrix("stiffness", m),
        Kp=sec.matrix("kp", m, diagonal=True),
        Kv=sec.matrix("kv", m, diagonal=True),
        potential=potential,
        sigma_min=sing.number("sigma_min", 0.02, positive=True),
        damping_max=sing.number("damping_max", 0.02, positive=True),
        null_stiffness=null.number("stiffness", 0.0, nonneg=True),
        null_damping=null.number("damping", 0.0, nonneg=True),
        torque_limit=None if limit is None else sec.vector("torque_limit", n, positive=True),
    )
    for s in (imp, sing, null, sec):
        s.done()
    return cfg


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


def parse_observer(sec: Section, robot: Robot, q0: np.ndarray, dt: float) -> ObserverConfig:
    """The ``observer`` section; q0 (nq,) and dt [s]: where and at what period gains that
    are designed (``{minimum: ...}``, ``{time_constant: ...}``) are designed."""
    dims = _dims(robot)
    n, m = robot.nv, robot.m
    lam, gamma, design = _gains(sec, robot, q0, dt)
    try:
        implied = implied_time_constants(robot, q0, lam[n:], gamma)
    except (np.linalg.LinAlgError, ValueError):
        implied = None  # an unobservable posture: the design reports it where it matters
    limits.check_gains(lam, implied, dt)
    unc = sec.section("uncertainty", required=False)
    uncertainty = Uncertainty(
        torque_bound=unc.vector("torque_bound", n, 0.0, nonneg=True),
        force_bound=unc.vector("force_bound", m, 0.0, nonneg=True),
        mass_error=unc.number("mass_error", 0.0, nonneg=True),
        force_rate=unc.vector("force_rate", m, 0.0, nonneg=True),
        velocity_noise=unc.vector("velocity_noise", n, 0.0, nonneg=True),
    )
    if uncertainty.mass_error >= 1.0:
        raise ConfigError(f"{unc.key('mass_error')}: got {uncertainty.mass_error}, expected < 1")
    alarm = sec.section("alarm", required=False)
    stream = sec.section("stream", required=False)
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
        ),
    )
    for s in (unc, alarm, stream, sec):
        s.done()
    return cfg


def _accommodation(sec: Section) -> AccommodationConfig:
    settle = sec.section("settle", required=False)
    window = settle.number("window", 0.0, nonneg=True)
    cfg = AccommodationConfig(
        activation=sec.choice("activation", ("after_detection", "always"), "after_detection"),
        correct_feedforward=sec.boolean("correct_feedforward", True),
        settle_window=window,
        settle_tolerance=settle.number("tolerance", 0.0 if window == 0 else REQUIRED, nonneg=True),
    )
    settle.done()
    sec.done()
    return cfg


def _simulation(sec: Section, init: Section, robot: Robot) -> SimulationConfig:
    dt = sec.number("dt", positive=True)
    horizon = sec.number("horizon", positive=True)
    if horizon < dt:
        raise ConfigError(f"{sec.key('horizon')}: got {horizon}, expected at least dt = {dt}")
    limits.check_horizon(dt, horizon, layout(robot.nq, robot.nv, robot.m).columns)
    angles = init.vector("q", robot.nv, broadcast=False)
    cfg = SimulationConfig(
        dt=dt,
        horizon=horizon,
        seed=sec.integer("seed", 0),
        q0=robot.integrate(robot.neutral(), np.array(angles)),
        v0=init.vector("v", robot.nv, 0.0),
    )
    init.done()
    sec.done()
    return cfg


def build_robot(spec: RobotSpec) -> Robot:
    """The arm of a robot section, its errors as config errors."""
    try:
        return spec.build()
    except FdiError as exc:
        raise ConfigError(f"robot: {exc}") from None


def parse_config(data: Any, *, name: str = "config", base: Path | None = None) -> Config:
    """Validate an already-parsed mapping (as from YAML) into a Config."""
    top = Section(data, "", base)
    spec = RobotSpec.parse(top.section("robot"))
    robot = build_robot(spec)
    n, m = robot.nv, robot.m
    dims = _dims(robot)
    out = top.section("output", required=False)
    trajectory = TRAJECTORIES.parse(top.section("trajectory", required=False), dims, "hold")
    simulation = _simulation(top.section("simulation"), top.section("initial"), robot)
    cfg = Config(
        name=name,
        path=None,
        robot=spec,
        plant=_plant(top.section("plant", required=False), n, m),
        controller=_controller(top.section("controller"), robot),
        observer=parse_observer(top.section("observer"), robot, simulation.q0, simulation.dt),
        accommodation=_accommodation(top.section("accommodation", required=False)),
        interaction=INTERACTIONS.parse(top.section("interaction"), dims),
        trajectory=trajectory,
        fault=FAULTS.parse(top.section("fault"), dims),
        simulation=simulation,
        output=OutputConfig(out.string("dir", None), out.boolean("plots", True)),
        n=n,
        m=m,
        contact=parse_contact(top.section("contact", required=False), robot),
    )
    u = cfg.observer.uncertainty
    cfg = replace(
        cfg,
        momentum=parse_momentum(
            top.section("momentum_observer", required=False),
            robot,
            (u.torque_bound, u.mass_error, u.force_rate, u.velocity_noise),
        ),
    )
    out.done()
    top.done()
    return cfg


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply ``key.path=value`` (value in YAML) to a raw config mapping, in place."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set: got {assignment!r}, expected key.path=value")
    value = read_yaml(text, f"--set {key}")
    set_key(data, key.strip(), value)


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` of a raw config mapping to ``value``, making sections as needed."""
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        child = node.get(part) if isinstance(node, dict) else None
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"--set: {'.'.join(parts[: i + 1])} is not a section")
        node = child
    node[parts[-1]] = value


def read_config(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The raw mapping of a config file (YAML read strictly, within limits)."""
    p = Path(path)
    data = read_yaml_file(p)
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: got {type(data).__name__}, expected a mapping of sections")
    return data


def load_config(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Config:
    """Read, override (``key.path=value`` strings) and validate a YAML config file."""
    p = Path(path)
    data = read_config(p)
    for item in overrides:
        apply_override(data, item)
    cfg = parse_config(data, name=p.stem, base=p.parent.resolve())
    return replace(cfg, path=str(p))
