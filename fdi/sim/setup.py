"""A run's arrays from a config and a scenario: ``build_run`` turns the experiment's
records into the plain arrays the engines advance (``fdi.sim.run.Run``), choosing the
engine, the plant's substeps and the noise streams."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np

from ..control.accommodation import accommodation_params, new_accommodation_state
from ..control.controller import controller_params, new_controller_state
from ..core import series
from ..core.bounds import MAX_SUBSTEPS
from ..core.clock import control_rate
from ..core.errors import ConfigError, FdiError
from ..model.rigid_body import new_terms, new_work
from ..model.robot import Robot
from ..observers.momentum_params import momentum_params, new_momentum_state
from ..observers.pi_params import ObserverConfig, Uncertainty, new_observer_state, observer_params
from ..world.contact import contact_params
from ..world.faults import Bias
from ..world.joint_limits import joint_stops
from ..world.names import INTEGRATOR_NAMES
from ..world.plant import new_plant_work, plant_params, plant_stiffness
from .experiment import Config
from .loop import LoopParams, LoopState
from .metrics import metrics_params, new_accumulator
from .names import ENGINES, SCENARIOS
from .run import Run, RunSetup

__all__ = ["ENGINES", "SCENARIOS", "build_run", "choose_engine", "ideal_observer"]

log = logging.getLogger("fdi")


def _normals(seed: int, stream: int, steps: int, size: int, needed: bool) -> np.ndarray:
    """Standard normals (steps, size) for one noise source, or none (0, size). Each source
    draws from its own stream of the run's seed, so adding one changes no other."""
    if not needed:
        return np.zeros((0, size))
    return np.random.default_rng([seed, stream]).standard_normal((steps, size))


def ideal_observer(obs: ObserverConfig, n: int, m: int) -> ObserverConfig:
    """The observer told it has no model or sensor uncertainty (``--ideal``); the force's
    rate bound stays, since the person's force changes within a period in any plant."""
    u = obs.uncertainty
    ideal = Uncertainty(np.zeros(n), np.zeros(m), 0.0, u.force_rate, np.zeros(n))
    return dataclasses.replace(obs, uncertainty=ideal)


def choose_engine(engine: str, robot: Robot, plant: str = "pinocchio") -> str:
    """The engine that will run: the compiled one falls back to the reference engine, and
    says so in one line, for joints the compiled kernels do not handle; with
    ``plant.engine: mujoco``, the MuJoCo engine (the compiled control step)."""
    if engine not in ENGINES:
        raise FdiError(f"engine: got {engine!r}, expected one of {', '.join(ENGINES)}")
    if plant == "mujoco":
        if engine == "reference":
            raise ConfigError(
                "engine: reference runs fdi's own plant in Python; plant.engine: mujoco runs "
                "the compiled control step against MuJoCo: use the compiled engine"
            )
        if robot.compiled is None:
            raise ConfigError(
                f"plant.engine: mujoco runs the compiled control step, which does not handle "
                f"the joints {', '.join(robot.unsupported_joints)} of {robot.name}"
            )
        return "mujoco"
    if engine == "compiled" and robot.compiled is None:
        log.warning(
            "fdi: the compiled engine does not handle the joints %s of %s; running the "
            "reference engine",
            ", ".join(robot.unsupported_joints),
            robot.name,
        )
        return "reference"
    return engine


def build_run(
    cfg: Config,
    scenario: str,
    *,
    ideal: bool = False,
    robot: Robot | None = None,
    engine: str = "compiled",
    record: bool = True,
    passive: Sequence[ObserverConfig] = (),
) -> RunSetup:
    """The arrays of one run of ``cfg`` in ``scenario``.

    ideal: the plant is the nominal model, noise-free, and the observer is told so (its
    declared uncertainty becomes zero): the textbook case. record: keep the time series
    (batches keep only the metrics). passive: extra observers computed beside the active one,
    never acted on.
    """
    if scenario not in SCENARIOS:
        raise FdiError(f"scenario: got {scenario!r}, expected one of {', '.join(SCENARIOS)}")
    robot = robot or cfg.robot.build()
    engine = choose_engine(engine, robot, cfg.plant.engine)
    n, m, nq = robot.nv, robot.m, robot.nq
    sim = cfg.simulation
    dt, steps = sim.dt, sim.steps
    scale = 1.0 if ideal else cfg.plant.mass_scale
    plant_robot = robot if scale == 1.0 else robot.with_mass_scale(scale)
    q0 = np.array(sim.q0, dtype=float)
    T0 = robot.terms(q0, np.zeros(n))
    faulty = scenario != "healthy"
    observers = [cfg.observer, *passive]
    if ideal:
        observers = [ideal_observer(o, n, m) for o in observers]
    ctrl = controller_params(cfg.controller, dt, n, m, robot.rotations)
    lo, hi = robot.limits
    fault = cfg.fault
    force_std = np.zeros(m) if ideal else np.array(cfg.plant.force_noise_std, dtype=float)
    vel_std = np.zeros(n) if ideal else np.array(cfg.plant.velocity_noise_std, dtype=float)
    lay = series.layout(nq, n, m)
    # --ideal tells the PI observer there is no uncertainty; the momentum observer keeps its
    # declarations, since a bound of zero would be crossed by its own trapezoid's error
    mo_cfg = cfg.momentum
    momentum = momentum_params(mo_cfg, robot, float(dt))
    params = LoopParams(
        dt=float(dt),
        rate=control_rate(float(dt)),
        steps=int(steps),
        faulty=faulty,
        force_code=int(cfg.interaction.code),
        force_p=np.array(cfg.interaction.params(T0.p), dtype=float),
        force_state=bool(cfg.interaction.state_dependent),
        sensed=engine == "mujoco",
        fault_code=int(fault.code),
        fault_p=np.array(fault.params(), dtype=float),
        traj_code=int(cfg.trajectory.code),
        traj_p=np.array(cfg.trajectory.params(T0.p, T0.R, robot.rotations), dtype=float),
        force_noise_std=force_std,
        velocity_noise_std=vel_std,
        observers=tuple(observer_params(o, n, m, robot.damping, robot.limits) for o in observers),
        momentum=momentum,
        ctrl=ctrl,
        accommodation=accommodation_params(cfg.accommodation, scenario == "accommodated"),
        metrics=metrics_params(
            fault.onset,
            faulty,
            cfg.observer.detection_start,
            fault.value if isinstance(fault, Bias) else None,
            lo,
            hi,
        ),
        true_Ad=ctrl.Ad.copy(),
        true_Bz=ctrl.Bz.copy(),
        col=lay.start.copy(),
    )
    z = np.zeros
    state = LoopState(
        observers=tuple(new_observer_state(n, m) for _ in observers),
        momentum=new_momentum_state(n, m, len(momentum.links)),
        ctrl=new_controller_state(n, m),
        fault_held=z(m + 1),
        accommodation=new_accommodation_state(m),
        w_used=z(m),
        z_true=z(2 * m),
        z_next=z(2 * m),
        acc=new_accumulator(n, m),
        tau_prev=z(n),
        f_true=z(m),
        f_sensor=z(m),
        f_meas=z(m),
        f_filter=z(m),
        f_ff=z(m),
        fault_true=z(m),
        dp_true=z(m),
        xi_true=z(m),
        pd=z(m),
        dpd=z(m),
        ddpd=z(m),
        Rd=z((3, 3)),
    )
    seed = int(sim.seed)
    compiled = engine != "reference"  # the MuJoCo engine runs the compiled sample
    rb, rbp = robot.compiled, plant_robot.compiled
    stiff = plant_stiffness(plant_robot, cfg.plant, q0, dt)
    if cfg.plant.substeps == 0 and stiff.substeps > MAX_SUBSTEPS:
        raise ConfigError(
            f"plant.substeps: auto needs {stiff.substeps} "
            f"{INTEGRATOR_NAMES[cfg.plant.integrator]} substeps per period for the stiff "
            f"joint {stiff.joint} ({stiff.rate:.0f} 1/s), more than {MAX_SUBSTEPS}: lock the "
            "joint, or shorten dt"
        )
    too_few = 0 < cfg.plant.substeps < stiff.substeps and not ideal
    plant = plant_params(
        cfg.plant,
        plant_robot.damping,
        ideal,
        stiff.substeps,
        contact_params(cfg.contact, plant_robot),
    )
    if cfg.plant.joint_limits:  # the stops are as stiff as the plant's own step allows
        plant = plant._replace(stops=joint_stops(plant_robot, q0, dt / plant.substeps))
    run = Run(
        rb=rb,
        work=new_work(rb) if compiled and rb is not None else None,
        terms=new_terms(n, m, robot.model.njoints - 1 if momentum.enabled else 0),
        rb_plant=rbp,
        work_plant=new_work(rbp) if compiled and rbp is not None else None,
        terms_plant=new_terms(n, m),
        plant=plant,
        plant_work=new_plant_work(nq, n, m),
        params=params,
        state=state,
        q=q0.copy(),
        v=np.array(sim.v0, dtype=float),
        v_meas=z(n),
        q_prev=q0.copy(),
        dq=z(n),
        dq_posture=z(n),
        posture=q0.copy(),
        force_noise=_normals(seed, 0, steps, m, bool(force_std.any())),
        velocity_noise=_normals(seed, 1, steps, n, bool(vel_std.any())),
        fault_noise=_normals(seed, 2, steps, m, faulty and fault.uses_noise),
        rec=z((steps if record else 0, lay.columns)),
        status=z(4),
    )
    return RunSetup(cfg, scenario, engine, robot, plant_robot, run, lay, stiff, too_few)
