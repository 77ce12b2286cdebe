"""The paper's experiment (Section 5): one closed-loop run per scenario.

Scenarios: 'healthy' (no fault), 'fault' (the sensor fault, no accommodation) and
'accommodated' (the fault, with w subtracted from the measured force, Section 4.3). The
observer runs in all three. ``fdi.sim.setup.build_run`` turns a config and a scenario
into the arrays of one run; ``simulate`` advances it with the compiled engine
(``fdi.sim.compiled_engine``, the default) or the Pinocchio engine
(``fdi.sim.pinocchio_engine``: Pinocchio, in Python); with ``plant.engine: mujoco``,
the MuJoCo engine (``fdi.sim.mujoco_engine``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import Any

import numpy as np

from ..core import series
from ..core.bounds import onset_warning
from ..core.errors import SimulationError
from ..core.jit import compile_notice
from ..core.record_address import pack
from ..model.robot import Robot
from ..observers.declarations import declaration_report
from ..observers.momentum_params import MomentumOutcome, outcome, paper_outcome
from ..observers.pi_params import DET_TIME, ObserverConfig
from ..world.pinocchio_plant import Plant
from .checks import failure, warn_substeps
from .compiled_engine import advance_packed
from .experiment import Config
from .metrics import Summary
from .mujoco_engine import advance_mujoco, mujoco_plant
from .pinocchio_engine import advance_reference
from .run import OK, ObserverOutcome, Run, RunResult, RunSetup
from .setup import ENGINES, SCENARIOS, build_run

__all__ = [
    "CHUNK",
    "ENGINES",
    "SCENARIOS",
    "execute",
    "result",
    "simulate",
    "simulate_all",
]

CHUNK = 2000  # samples per compiled call: Ctrl-C is seen between chunks (about 20 ms here)
log = logging.getLogger("fdi")


def _advancer(setup: RunSetup) -> Callable[[int], None]:
    """What advances the setup's run to a sample on its engine, built once for every chunk:
    the run packed once, and the compiled loop compiled (or loaded) here, outside the
    run's timing."""
    R = setup.run
    if setup.engine == "reference":
        plant = Plant(setup.plant_robot, R.plant)
        return lambda k_end: advance_reference(R, k_end, setup.robot, plant)
    mujoco = mujoco_plant(setup) if setup.engine == "mujoco" else None
    packed = pack(R)
    with compile_notice():
        advance_packed(packed, int(R.status[0]))
    if mujoco is not None:
        return lambda k_end: advance_mujoco(packed, k_end, mujoco)
    return partial(advance_packed, packed)


def execute(setup: RunSetup) -> bool:
    """Advance the run to its end; False when a KeyboardInterrupt stopped it (what was done
    is kept). A non-finite state raises SimulationError."""
    R = setup.run
    steps = R.params.steps
    advance_to = _advancer(setup)
    start = time.perf_counter()
    try:
        while int(R.status[0]) < steps and R.status[1] == OK:
            advance_to(min(int(R.status[0]) + CHUNK, steps))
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
        axis_names=robot.axis_names,
        wall=setup.wall,
        completed=completed and k == R.params.steps,
        engine=setup.engine,
        diagnosis=diagnosis_outcome(R, robot),
        declarations=declarations_outcome(R),
    )
    rec = series.split(R.rec[:k], setup.layout) if R.rec.shape[0] else {}
    names = robot.axis_names
    passive = []
    for o in R.state.observers[1:]:
        det = float(o.scal[DET_TIME])
        isolated = [names[i] for i in range(robot.m) if o.isolated[i] > 0]
        passive.append(ObserverOutcome(None if np.isnan(det) else det, isolated, o.w.copy()))
    return RunResult(setup.scenario, rec, summary, summary.completed, passive, failure(setup))


def diagnosis_outcome(R: Run, robot: Robot) -> MomentumOutcome:
    """The run's diagnosis (``fdi.observers.momentum_params.MomentumOutcome``). Without a
    momentum observer, the paper's: every alarm of the PI observer is a sensor fault."""
    if R.params.momentum.enabled:
        return outcome(R.params.momentum, R.state.momentum, robot)
    det = float(R.state.observers[0].scal[DET_TIME])
    return paper_outcome(None if np.isnan(det) else det)


def declarations_outcome(R: Run) -> dict[str, Any] | None:
    """What the run observed of the declared force rate, F/T noise and velocity noise
    (``fdi.observers.declarations``; None without a momentum observer)."""
    P = R.params.momentum
    return declaration_report(P.declarations, R.state.momentum.declarations) if P.enabled else None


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
