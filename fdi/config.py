"""The experiment as data: YAML read once, into frozen dataclasses, validated strictly.

Shapes are checked against the arm: ``n`` is the robot's nv, ``m`` its task dimension, so
loading a config builds the robot model once (a few milliseconds). Every section and key is
documented in docs/config.md; configs/reyes_kelly.yaml is the reference instance.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, FdiError
from .gains import design_gamma, design_lambda
from .robot import Robot, load_robot
from .schema import REQUIRED, Section, read_yaml

__all__ = [
    "AccommodationConfig",
    "Config",
    "ControllerConfig",
    "FaultConfig",
    "InteractionConfig",
    "ObserverConfig",
    "PlantConfig",
    "RobotSpec",
    "SimulationConfig",
    "ThresholdConfig",
    "TrajectoryConfig",
    "apply_override",
    "load_config",
]

INTERACTION_KINDS = ("none", "tanh", "constant", "step", "ramp", "sine", "hand")
TRAJECTORY_KINDS = ("hold", "sine", "circle")
FAULT_KINDS = ("bias", "drift", "gain", "stuck", "spikes", "noise")
THRESHOLD_KINDS = ("constant", "paper", "bound")


@dataclass(frozen=True)
class RobotSpec:
    """How to build the arm; see ``fdi.load_robot``. gravity: world frame [m/s^2]."""

    source: str
    ee_frame: str | None
    task: str
    locked_joints: tuple[str, ...] | None
    gravity: tuple[float, float, float]
    viscous_friction: tuple[float, ...] | None  # None: the URDF's joint damping

    def build(self) -> Robot:
        return load_robot(
            self.source,
            ee_frame=self.ee_frame,
            task=self.task,
            locked_joints=self.locked_joints,
            gravity=self.gravity,
            viscous_friction=self.viscous_friction,
        )


@dataclass(frozen=True)
class PlantConfig:
    """The true arm: the nominal model plus what the nominal model does not know.

    coulomb_positive, coulomb_negative: Coulomb friction magnitude for v > 0 and v < 0,
        (n,) [N m]; the torque opposes motion: -f_C tanh(v / coulomb_velocity).
    coulomb_velocity: regularisation speed of sign(v) [rad/s].
    mass_scale: every link's mass and inertia multiplied by this (parameter error).
    force_noise_std: white noise on the force sensor, (m,) [N].
    substeps: RK4 substeps per control period.
    """

    coulomb_positive: np.ndarray  # (n,)
    coulomb_negative: np.ndarray  # (n,)
    coulomb_velocity: float
    mass_scale: float
    force_noise_std: np.ndarray  # (m,)
    substeps: int


@dataclass(frozen=True)
class ControllerConfig:
    """Impedance control, Eqs. (5)-(11).

    Md, Bd, Kd: target impedance [kg], [N s/m], [N/m], (m, m); Kp, Kv: PD gains on the
    impedance error [N/m], [N s/m], diagonal (m, m). potential: 'quadratic' or 'saturating'
    (gradient Kp s tanh(xi / s), s = saturation [m]). sigma_min: smallest singular value of
    J under which damping starts and the singular flag is raised [m]; damping_max: the
    damping at sigma = 0 [m]. null_stiffness, null_damping: joint posture and damping gains
    of the null-space term [1/s^2], [1/s]. torque_limit: |tau| bound, (n,) [N m], or None.
    """

    Md: np.ndarray
    Bd: np.ndarray
    Kd: np.ndarray
    Kp: np.ndarray
    Kv: np.ndarray
    potential: str
    saturation: float | None
    sigma_min: float
    damping_max: float
    null_stiffness: float
    null_damping: float
    torque_limit: np.ndarray | None


@dataclass(frozen=True)
class ThresholdConfig:
    """A threshold on ||e_x||: 'constant' (value), 'paper' (Eq. 16 with Eq. 27's levels and
    the neighbourhood upsilon [rad/s]) or 'bound' (from the declared uncertainty, plus
    floor, which covers the sampling residual of the discrete observer). A 'bound' threshold
    tests the norm ||e_x|| against the norm of the per-component bounds, or, componentwise,
    every |e_i| against its own bound."""

    kind: str
    value: float
    levels: tuple[float, float, float, float]
    upsilon: float
    floor: float = 0.0
    componentwise: bool = False


@dataclass(frozen=True)
class ObserverConfig:
    """The PI fault observer, Eqs. (13), (16)-(18).

    Lambda: diagonal of Lambda, (2n,) [1/s]; Gamma: learning rate, (m, m), given or designed
    from a time constant at the initial posture (fdi.gains.design_gamma).
    torque_bound: declared bound on unknown joint torques, (n,) [N m]; force_bound: on
    force-sensor noise, (m,) [N]; mass_error: declared relative mass/inertia error.
    gate: 'detection' (w adapts only after the alarm latched) or 'none' (the paper's).
    projection: 'box' (lower, upper (m,) [N]) or 'ball' (radius [N]).
    isolation: |w_i| above this [N] after the alarm marks axis i faulty.
    detection_start: the alarm is armed from this time on [s] (the paper's T).
    """

    Lambda: np.ndarray  # (2n,)
    Gamma: np.ndarray  # (m, m)
    dead_zone: ThresholdConfig
    detection: ThresholdConfig
    torque_bound: np.ndarray  # (n,)
    force_bound: np.ndarray  # (m,)
    mass_error: float
    gate: str
    projection: str
    lower: np.ndarray  # (m,)
    upper: np.ndarray  # (m,)
    radius: float
    isolation: float
    detection_start: float


@dataclass(frozen=True)
class AccommodationConfig:
    """Section 4.3: activation 'after_detection' or 'always'; correct_feedforward also
    subtracts w from the J^T f term of Eq. (9)."""

    activation: str
    correct_feedforward: bool


@dataclass(frozen=True)
class InteractionConfig:
    """The force f_ext the arm exerts on the person, Eq. (1)'s sign (see docs/model.md).

    amplitude (m,) [N]; rate [1/s] (tanh); onset, duration [s]; frequency [Hz];
    hand: stiffness, damping (m,) [N/m], [N s/m], anchor offset from the start (m,) [m].
    """

    kind: str
    amplitude: np.ndarray
    rate: float
    onset: float
    duration: float
    frequency: float
    stiffness: np.ndarray
    damping: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True)
class TrajectoryConfig:
    """p_d: 'hold' (the start position plus offset), 'sine' (amplitude (m,) [m] at frequency
    [Hz]) or 'circle' (radius [m] at frequency [Hz] in the plane of the first two axes)."""

    kind: str
    offset: np.ndarray
    amplitude: np.ndarray
    radius: float
    frequency: float


@dataclass(frozen=True)
class FaultConfig:
    """Force-sensor fault, Eq. (12): 'bias' (value (m,) [N] from onset [s]), 'drift' (value
    reached after duration [s]), 'gain' (measured = scale * true), 'stuck' (held at onset),
    'spikes' (value every period [s]) and 'noise' (std (m,) [N])."""

    kind: str
    onset: float
    value: np.ndarray
    duration: float
    scale: float
    period: float
    std: np.ndarray


@dataclass(frozen=True)
class SimulationConfig:
    """dt: control period [s]; horizon [s]; seed of every random draw; q0 (nq,), v0 (n,)."""

    dt: float
    horizon: float
    seed: int
    q0: np.ndarray
    v0: np.ndarray


@dataclass(frozen=True)
class Config:
    """A whole experiment. name: the config file's stem; out_dir: default output folder."""

    name: str
    path: str | None
    robot: RobotSpec
    plant: PlantConfig
    controller: ControllerConfig
    observer: ObserverConfig
    accommodation: AccommodationConfig
    interaction: InteractionConfig
    trajectory: TrajectoryConfig
    fault: FaultConfig
    simulation: SimulationConfig
    out_dir: str | None
    plots: bool
    n: int
    m: int


# -- sections ---------------------------------------------------------------------------------
def _robot(sec: Section) -> RobotSpec:
    source = sec.string("source")
    assert source is not None
    if (source.endswith(".urdf") or "/" in source) and not os.path.isabs(source) and sec.base:
        source = str((sec.base / source).resolve())
    locked = sec.strings("locked_joints") if sec.has("locked_joints") else None
    gravity = sec.vector("gravity", 3, [0.0, 0.0, -9.81], broadcast=False)
    sec.raw("viscous_friction", "urdf")  # checked against n once the arm is built
    spec = RobotSpec(
        source,
        sec.string("ee_frame", None),
        sec.string("task", "xyz") or "xyz",
        locked,
        (float(gravity[0]), float(gravity[1]), float(gravity[2])),
        None,
    )
    sec.done()
    return spec


def _viscous(sec: Section, n: int) -> tuple[float, ...] | None:
    value = sec.data.get("viscous_friction", "urdf")
    if value == "urdf":
        return None
    return tuple(float(x) for x in sec.vector("viscous_friction", n, nonneg=True))


def _plant(sec: Section, n: int, m: int) -> PlantConfig:
    c = sec.section("coulomb", required=False)
    pos = c.vector("positive", n, 0.0, nonneg=True)
    plant = PlantConfig(
        coulomb_positive=pos,
        coulomb_negative=c.vector("negative", n, pos.tolist(), nonneg=True),
        coulomb_velocity=c.number("velocity", 0.01, positive=True),
        mass_scale=sec.number("mass_scale", 1.0, positive=True),
        force_noise_std=sec.vector("force_noise_std", m, 0.0, nonneg=True),
        substeps=sec.integer("substeps", 1, minimum=1),
    )
    c.done()
    sec.done()
    return plant


def _controller(sec: Section, n: int, m: int) -> ControllerConfig:
    imp = sec.section("impedance")
    pot = sec.section("potential", required=False)
    kind = pot.choice("kind", ("quadratic", "saturating"), "quadratic")
    sat = pot.number("saturation", positive=True) if kind == "saturating" else None
    sing = sec.section("singularity", required=False)
    null = sec.section("null_space", required=False)
    limit = sec.raw("torque_limit", None)
    cfg = ControllerConfig(
        Md=imp.matrix("inertia", m),
        Bd=imp.matrix("damping", m),
        Kd=imp.matrix("stiffness", m),
        Kp=sec.matrix("kp", m, diagonal=True),
        Kv=sec.matrix("kv", m, diagonal=True),
        potential=kind,
        saturation=sat,
        sigma_min=sing.number("sigma_min", 0.02, positive=True),
        damping_max=sing.number("damping_max", 0.02, positive=True),
        null_stiffness=null.number("stiffness", 0.0, nonneg=True),
        null_damping=null.number("damping", 0.0, nonneg=True),
        torque_limit=None if limit is None else sec.vector("torque_limit", n, positive=True),
    )
    for s in (imp, pot, sing, null, sec):
        s.done()
    return cfg


def _threshold(sec: Section) -> ThresholdConfig:
    kind = sec.choice("kind", THRESHOLD_KINDS)
    value = sec.number("value", nonneg=True) if kind == "constant" else 0.0
    levels = (10.0, 9.8, 2.0, 0.0)
    upsilon = 0.0
    if kind == "paper":
        lv = sec.vector("levels", 4, list(levels), nonneg=True, broadcast=False)
        levels = (float(lv[0]), float(lv[1]), float(lv[2]), float(lv[3]))
        upsilon = sec.number("upsilon", nonneg=True)
    floor = sec.number("floor", 0.0, nonneg=True) if kind == "bound" else 0.0
    test = sec.choice("test", ("norm", "componentwise"), "norm") if kind == "bound" else "norm"
    sec.done()
    return ThresholdConfig(kind, value, levels, upsilon, floor, test == "componentwise")


def _gamma(sec: Section, robot: Robot, q0: np.ndarray, lambda_v: np.ndarray) -> np.ndarray:
    """Gamma as a matrix, or designed from ``{time_constant: tau}`` at the initial posture."""
    raw = sec.raw("gamma")
    if not isinstance(raw, dict):
        return sec.matrix("gamma", robot.m)
    g = sec.section("gamma")
    tau = g.number("time_constant", positive=True)
    rho = g.number("regularization", 0.05, nonneg=True)
    g.done()
    fastest = 1.0 / float(lambda_v.min())
    if tau < fastest:
        raise ConfigError(
            f"{g.key('time_constant')}: got {tau}, expected at least 1 / min(lambda_v) = "
            f"{fastest:.4g} s, so that the state error settles faster than the fault estimate"
        )
    gamma = design_gamma(robot, q0, lambda_v, tau, rho)
    gamma.setflags(write=False)
    return gamma


def _lambda(sec: Section, robot: Robot, q0: np.ndarray, dt: float) -> np.ndarray:
    """Lambda's diagonal (2n,), given, or designed from ``{minimum: l}`` at the posture."""
    if not isinstance(sec.raw("lambda"), dict):
        return np.diag(sec.matrix("lambda", 2 * robot.nv, diagonal=True)).copy()
    g = sec.section("lambda")
    lam = design_lambda(robot, q0, g.number("minimum", positive=True), dt)
    g.done()
    return lam


def _observer(sec: Section, robot: Robot, q0: np.ndarray, dt: float) -> ObserverConfig:
    n, m = robot.nv, robot.m
    dz = _threshold(sec.section("dead_zone"))
    det = _threshold(sec.section("detection"))
    for key, t in (("dead_zone", dz), ("detection", det)):
        if t.kind == "paper" and n != 2:
            raise ConfigError(
                f"{sec.key(key)}.kind: got 'paper', but Eq. (27) is written for n=2 joints and "
                f"this arm has n={n}; expected 'bound' or 'constant'"
            )
    unc = sec.section("uncertainty", required=False)
    proj = sec.section("projection")
    pkind = proj.choice("kind", ("box", "ball"))
    if pkind == "box":
        lower = proj.vector("lower", m)
        upper = proj.vector("upper", m)
        bad = np.flatnonzero(lower >= upper)
        if bad.size:
            raise ConfigError(
                f"{proj.key('lower')}: got {lower.tolist()} against upper {upper.tolist()}, "
                "expected lower < upper on every axis"
            )
        if np.any(lower > 0) or np.any(upper < 0):
            raise ConfigError(
                f"{proj.key('lower')}: the box [{lower.tolist()}, {upper.tolist()}] must contain "
                "0, the healthy value of the fault"
            )
        radius = float("inf")
    else:
        radius = proj.number("radius", positive=True)
        lower = upper = np.full(m, np.inf)
    lam = _lambda(sec, robot, q0, dt)
    cfg = ObserverConfig(
        Lambda=lam,
        Gamma=_gamma(sec, robot, q0, lam[n:]),
        dead_zone=dz,
        detection=det,
        torque_bound=unc.vector("torque_bound", n, 0.0, nonneg=True),
        force_bound=unc.vector("force_bound", m, 0.0, nonneg=True),
        mass_error=unc.number("mass_error", 0.0, nonneg=True),
        gate=sec.choice("gate", ("detection", "none"), "detection"),
        projection=pkind,
        lower=lower,
        upper=upper,
        radius=radius,
        isolation=sec.number("isolation", 1.0, positive=True),
        detection_start=sec.number("detection_start", 0.0, nonneg=True),
    )
    if cfg.mass_error >= 1.0:
        raise ConfigError(f"{unc.key('mass_error')}: got {cfg.mass_error}, expected < 1")
    cfg.Lambda.setflags(write=False)
    for s in (unc, proj, sec):
        s.done()
    return cfg


def _accommodation(sec: Section) -> AccommodationConfig:
    cfg = AccommodationConfig(
        activation=sec.choice("activation", ("after_detection", "always"), "after_detection"),
        correct_feedforward=sec.boolean("correct_feedforward", True),
    )
    sec.done()
    return cfg


def _interaction(sec: Section, m: int) -> InteractionConfig:
    kind = sec.choice("kind", INTERACTION_KINDS)
    zeros = [0.0] * m
    uses = {
        "tanh": ("amplitude", "rate"),
        "constant": ("amplitude",),
        "step": ("amplitude", "onset"),
        "ramp": ("amplitude", "onset", "duration"),
        "sine": ("amplitude", "frequency"),
        "hand": ("stiffness", "damping", "offset"),
        "none": (),
    }[kind]
    req = lambda key, default: REQUIRED if key in uses else default  # noqa: E731
    cfg = InteractionConfig(
        kind=kind,
        amplitude=sec.vector("amplitude", m, req("amplitude", zeros)),
        rate=sec.number("rate", req("rate", 0.0), positive="rate" in uses),
        onset=sec.number("onset", req("onset", 0.0), nonneg=True),
        duration=sec.number("duration", req("duration", 1.0), positive=True),
        frequency=sec.number("frequency", req("frequency", 0.0), positive="frequency" in uses),
        stiffness=sec.vector("stiffness", m, req("stiffness", zeros), nonneg=True),
        damping=sec.vector("damping", m, req("damping", zeros), nonneg=True),
        offset=sec.vector("offset", m, req("offset", zeros)),
    )
    _refuse_unused(
        sec,
        uses,
        ("amplitude", "rate", "onset", "duration", "frequency", "stiffness", "damping", "offset"),
        kind,
    )
    sec.done()
    return cfg


def _trajectory(sec: Section, m: int) -> TrajectoryConfig:
    kind = sec.choice("kind", TRAJECTORY_KINDS, "hold")
    uses = {"hold": (), "sine": ("amplitude", "frequency"), "circle": ("radius", "frequency")}
    need = uses[kind]
    if kind == "circle" and m < 2:
        raise ConfigError(f"{sec.key('kind')}: got 'circle', expected m >= 2 task axes")
    cfg = TrajectoryConfig(
        kind=kind,
        offset=sec.vector("offset", m, 0.0),
        amplitude=sec.vector("amplitude", m, REQUIRED if "amplitude" in need else 0.0),
        radius=sec.number("radius", REQUIRED if "radius" in need else 0.0, nonneg=True),
        frequency=sec.number(
            "frequency", REQUIRED if "frequency" in need else 0.0, positive="frequency" in need
        ),
    )
    _refuse_unused(sec, need, ("amplitude", "radius", "frequency"), kind)
    sec.done()
    return cfg


def _fault(sec: Section, m: int) -> FaultConfig:
    kind = sec.choice("kind", FAULT_KINDS)
    uses = {
        "bias": ("value",),
        "drift": ("value", "duration"),
        "gain": ("scale",),
        "stuck": (),
        "spikes": ("value", "period"),
        "noise": ("std",),
    }[kind]
    need = lambda key, default: REQUIRED if key in uses else default  # noqa: E731
    cfg = FaultConfig(
        kind=kind,
        onset=sec.number("onset", nonneg=True),
        value=sec.vector("value", m, need("value", 0.0)),
        duration=sec.number("duration", need("duration", 1.0), positive=True),
        scale=sec.number("scale", need("scale", 1.0), nonneg=True),
        period=sec.number("period", need("period", 1.0), positive=True),
        std=sec.vector("std", m, need("std", 0.0), nonneg=True),
    )
    _refuse_unused(sec, uses, ("value", "duration", "scale", "period", "std"), kind)
    sec.done()
    return cfg


def _refuse_unused(sec: Section, uses: Iterable[str], keys: Sequence[str], kind: str) -> None:
    for key in keys:
        if key not in uses and key in sec.data:
            raise ConfigError(
                f"{sec.key(key)}: not used by kind {kind!r}; its keys are: "
                + (", ".join(uses) or "none")
            )


def _simulation(sec: Section, init: Section, robot: Robot) -> SimulationConfig:
    dt = sec.number("dt", positive=True)
    horizon = sec.number("horizon", positive=True)
    if horizon < dt:
        raise ConfigError(f"{sec.key('horizon')}: got {horizon}, expected at least dt = {dt}")
    angles = init.vector("q", robot.nv, broadcast=False)
    q0 = robot.integrate(robot.neutral(), np.array(angles))
    q0.setflags(write=False)
    cfg = SimulationConfig(
        dt=dt,
        horizon=horizon,
        seed=sec.integer("seed", 0),
        q0=q0,
        v0=init.vector("v", robot.nv, 0.0),
    )
    init.done()
    sec.done()
    return cfg


# -- entry points -----------------------------------------------------------------------------
def parse_config(data: Any, *, name: str = "config", base: Path | None = None) -> Config:
    """Validate an already-parsed mapping (as from YAML) into a Config."""
    top = Section(data, "", base)
    rsec = top.section("robot")
    spec = _robot(rsec)
    try:
        robot = spec.build()
    except FdiError as exc:
        raise ConfigError(f"robot: {exc}") from None
    n, m = robot.nv, robot.m
    viscous = _viscous(rsec, n)
    if viscous is not None:
        spec = replace(spec, viscous_friction=viscous)
    out = top.section("output", required=False)
    trajectory = _trajectory(top.section("trajectory", required=False), m)
    rot = robot.angular
    if rot.size and (
        np.any(trajectory.amplitude[rot] != 0) or (trajectory.kind == "circle" and np.any(rot < 2))
    ):
        raise ConfigError(
            f"trajectory: rotation entries {rot.tolist()} of task {spec.task!r} are held "
            "(R_d = exp3(offset) R0); expected zero amplitude there and circle axes that "
            "are translations"
        )
    simulation = _simulation(top.section("simulation"), top.section("initial"), robot)
    cfg = Config(
        name=name,
        path=None,
        robot=spec,
        plant=_plant(top.section("plant", required=False), n, m),
        controller=_controller(top.section("controller"), n, m),
        observer=_observer(top.section("observer"), robot, simulation.q0, simulation.dt),
        accommodation=_accommodation(top.section("accommodation", required=False)),
        interaction=_interaction(top.section("interaction"), m),
        trajectory=trajectory,
        fault=_fault(top.section("fault"), m),
        simulation=simulation,
        out_dir=out.string("dir", None),
        plots=out.boolean("plots", True),
        n=n,
        m=m,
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
    parts = key.strip().split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        child = node.get(part) if isinstance(node, dict) else None
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"--set: {'.'.join(parts[: i + 1])} is not a section")
        node = child
    node[parts[-1]] = value


def load_config(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Config:
    """Read, override (``key.path=value`` strings) and validate a YAML config file."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {str(p)!r}")
    data = read_yaml(p.read_text(), str(p))
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: got {type(data).__name__}, expected a mapping of sections")
    for item in overrides:
        apply_override(data, item)
    cfg = parse_config(data, name=p.stem, base=p.parent.resolve())
    return replace(cfg, path=str(p))
