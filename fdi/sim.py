"""The paper's experiment (Section 5): one closed-loop run per scenario.

Scenarios: 'healthy' (no fault), 'fault' (the sensor fault, no accommodation) and
'accommodated' (the fault, with w subtracted from the measured force, Section 4.3). The
observer runs in all three. ``build_run`` turns a config and a scenario into the arrays
of one run; ``simulate`` advances it with the compiled engine (``fdi.engine``, the
default) or the reference engine (``fdi.reference``: Pinocchio, in Python).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np

from . import series
from .accommodation import accommodation_params, new_accommodation_state
from .clock import control_rate
from .contact import contact_params
from .control_loop import LoopParams, LoopState
from .controller import controller_params, new_controller_state
from .engine import advance
from .errors import ConfigError, FdiError, SimulationError
from .faults import Bias
from .limits import MAX_SUBSTEPS, onset_warning
from .metrics import Summary, metrics_params, new_accumulator
from .momentum import momentum_params, new_momentum_state, outcome
from .observer_state import DET_TIME, new_observer_state, observer_params
from .plant import Plant, new_plant_work, plant_params, stiffness
from .records import Config, ObserverConfig, Uncertainty
from .reference import advance_reference
from .rigid_body import new_terms, new_work
from .robot import Robot
from .run import OK, Run, RunSetup
from .run_checks import failure, warn_substeps

__all__ = [
    "ENGINES",
    "SCENARIOS",
    "ObserverOutcome",
    "RunResult",
    "RunSetup",
    "build_run",
    "simulate",
    "simulate_all",
]

SCENARIOS = ("healthy", "fault", "accommodated")
ENGINES = ("compiled", "reference")
CHUNK = 2000  # samples per compiled call: Ctrl-C is seen between chunks (about 20 ms here)
AXES = ("x", "y", "z", "rx", "ry", "rz")
log = logging.getLogger("fdi")


class ObserverOutcome(NamedTuple):
    """Where an observer ended: detection time [s] or None, axes it isolated, w (m,) [N]."""

    detection_time: float | None
    isolated: list[str]
    w: np.ndarray


@dataclasses.dataclass
class RunResult:
    """One run. series: time series by name (docs/series.md), first axis time, empty when
    not recorded; summary: its metrics; completed: False when the run was interrupted;
    passive: the outcome of each passive observer, in the order given."""

    name: str
    series: dict[str, np.ndarray]
    summary: Summary
    completed: bool = True
    passive: list[ObserverOutcome] = dataclasses.field(default_factory=list)
    error: str | None = None  # why the run stopped early (batches report, not raise)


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


def choose_engine(engine: str, robot: Robot) -> str:
    """The engine that will run: the compiled one falls back to the reference engine, and
    says so in one line, for joints the compiled kernels do not handle."""
    if engine not in ENGINES:
        raise FdiError(f"engine: got {engine!r}, expected one of {', '.join(ENGINES)}")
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
    engine = choose_engine(engine, robot)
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
    mo_cfg = cfg.momentum
    if ideal and mo_cfg is not None:  # told there is no uncertainty, like the PI observer
        mo_cfg = dataclasses.replace(
            mo_cfg, torque_bound=np.zeros(n), mass_error=0.0, velocity_noise=np.zeros(n)
        )
    momentum = momentum_params(mo_cfg, robot, float(dt))
    params = LoopParams(
        dt=float(dt),
        rate=control_rate(float(dt)),
        steps=int(steps),
        faulty=faulty,
        force_code=int(cfg.interaction.code),
        force_p=np.array(cfg.interaction.params(T0.p), dtype=float),
        force_state=bool(cfg.interaction.state_dependent),
        fault_code=int(fault.code),
        fault_p=np.array(fault.params(), dtype=float),
        traj_code=int(cfg.trajectory.code),
        traj_p=np.array(cfg.trajectory.params(T0.p, T0.R, robot.rotations), dtype=float),
        force_noise_std=force_std,
        velocity_noise_std=vel_std,
        observers=tuple(observer_params(o, n, m, robot.damping) for o in observers),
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
    compiled = engine == "compiled"
    rb, rbp = robot.compiled, plant_robot.compiled
    stiff = stiffness(plant_robot, cfg.plant, q0, dt)
    if cfg.plant.substeps == 0 and stiff.substeps > MAX_SUBSTEPS:
        raise ConfigError(
            f"plant.substeps: auto needs {stiff.substeps} RK4 substeps per period for the stiff "
            f"joint {stiff.joint} ({stiff.rate:.0f} 1/s), more than {MAX_SUBSTEPS}: lock the "
            "joint, or shorten dt"
        )
    too_few = 0 < cfg.plant.substeps < stiff.substeps and not ideal
    run = Run(
        rb=rb,  # type: ignore[arg-type]
        work=new_work(rb) if compiled else None,  # type: ignore[arg-type]
        terms=new_terms(n, m, robot.model.njoints - 1 if momentum.enabled else 0),
        rb_plant=rbp,  # type: ignore[arg-type]
        work_plant=new_work(rbp) if compiled else None,  # type: ignore[arg-type]
        terms_plant=new_terms(n, m),
        plant=plant_params(
            cfg.plant,
            plant_robot.damping,
            ideal,
            stiff.substeps,
            contact_params(cfg.contact, plant_robot),
        ),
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


def execute(setup: RunSetup) -> bool:
    """Advance the run to its end; False when a KeyboardInterrupt stopped it (what was done
    is kept). A non-finite state raises SimulationError."""
    R = setup.run
    steps = R.params.steps
    plant = Plant(setup.plant_robot, R.plant) if setup.engine == "reference" else None
    if plant is None:
        advance(R, int(R.status[0]))  # compiles (or loads the cache) outside the timing
    start = time.perf_counter()
    try:
        while int(R.status[0]) < steps and R.status[1] == OK:
            k_end = min(int(R.status[0]) + CHUNK, steps)
            if plant is None:
                advance(R, k_end)
            else:
                advance_reference(R, k_end, setup.robot, plant)
    except KeyboardInterrupt:
        return False
    finally:
        setup.wall += time.perf_counter() - start
    message = failure(setup)
    if message is not None:
        raise SimulationError(message)
    return True


def result(setup: RunSetup, completed: bool) -> RunResult:
    """The recorded series and the summary of a run that has been advanced."""
    R, cfg, robot = setup.run, setup.cfg, setup.robot
    k = int(R.status[0])
    active = R.state.observers[0]
    summary = Summary.build(
        R.state.acc,
        n=robot.nv,
        m=robot.m,
        dt=cfg.simulation.dt,
        rate=R.params.rate,
        onset=cfg.fault.onset,
        faulty=setup.scenario != "healthy",
        fault_kind=cfg.fault.kind,
        detection_time=float(active.scal[DET_TIME]),
        isolated=active.isolated > 0,
        axis_names=axis_names(robot),
        wall=setup.wall,
        completed=completed and k == R.params.steps,
        engine=setup.engine,
        diagnosis=diagnosis_outcome(R, robot),
    )
    rec = series.split(R.rec[:k], setup.layout) if R.rec.shape[0] else {}
    names = axis_names(robot)
    passive = []
    for o in R.state.observers[1:]:
        det = float(o.scal[DET_TIME])
        isolated = [names[i] for i in range(robot.m) if o.isolated[i] > 0]
        passive.append(ObserverOutcome(None if np.isnan(det) else det, isolated, o.w.copy()))
    return RunResult(setup.scenario, rec, summary, summary.completed, passive, failure(setup))


def diagnosis_outcome(R: Run, robot: Robot) -> tuple[str, float | None, str | None]:
    """The run's diagnosis, its time [s] and the contact's link. Without a momentum
    observer, the paper's: every alarm of the PI observer is a sensor fault."""
    if R.params.momentum.enabled:
        return outcome(R.state.momentum, robot)
    det = float(R.state.observers[0].scal[DET_TIME])
    return ("none", None, None) if np.isnan(det) else ("sensor_fault", det, None)


def axis_names(robot: Robot) -> list[str]:
    """The task axes' names: x, y, z, rx, ry, rz (rotations about the world axes)."""
    return [AXES[r] for r in robot.rows]


def simulate(
    cfg: Config,
    scenario: str,
    *,
    ideal: bool = False,
    robot: Robot | None = None,
    engine: str = "compiled",
    record: bool = True,
    passive: Sequence[ObserverConfig] = (),
) -> RunResult:
    """Run one scenario of ``cfg`` (see ``build_run`` for the arguments).

    A KeyboardInterrupt ends the run early and returns what was recorded, with
    ``completed=False``.
    """
    setup = build_run(
        cfg, scenario, ideal=ideal, robot=robot, engine=engine, record=record, passive=passive
    )
    warn_substeps([setup])
    return result(setup, execute(setup))


def simulate_all(
    cfg: Config,
    scenarios: Sequence[str] = SCENARIOS,
    *,
    ideal: bool = False,
    robot: Robot | None = None,
    engine: str = "compiled",
) -> Iterator[RunResult]:
    """Run several scenarios, yielding each result as it finishes, in the order given; an
    interrupted one is yielded (``completed=False``) and ends the sequence."""
    robot = robot or cfg.robot.build()
    late = onset_warning(float(cfg.fault.onset), cfg.simulation.horizon)
    if late and any(s != "healthy" for s in scenarios):
        log.warning("fdi: %s: %s", cfg.name, late)
    for name in scenarios:
        r = simulate(cfg, name, ideal=ideal, robot=robot, engine=engine)
        yield r
        if not r.completed:
            return
