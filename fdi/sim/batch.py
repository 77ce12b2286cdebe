"""Batches of runs on the compiled engine, spread over threads.

``vary`` makes the config of one run from a base config and per-run values (posture,
fault, seed) without reading any file, designing the observer's gains again at a new
posture when the base config designs them. ``simulate_batch`` builds the runs and
advances them on ``workers`` Python threads, each running the one compiled loop
(``fdi.sim.compiled_engine.advance``), which releases the GIL: as fast as a loop that
numba parallelises itself (measured here), with no second loop to compile and no typed
list to build in every process. A run inside a batch is bit for bit the run alone: runs
share nothing writable, and nothing in the arithmetic depends on the batch or the threads.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import threading
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

import numpy as np

from ..core.errors import FdiError, SimulationError
from ..core.jit import compile_notice
from ..core.record_address import pack
from ..model.robot import Robot
from ..model.spec import RobotSpec
from ..observers.gains import design_gamma, design_lambda
from .checks import warn_substeps
from .compiled_engine import advance, advance_packed
from .experiment import Config
from .run import OK, RunResult, RunSetup
from .scenarios import CHUNK, execute, result
from .setup import build_run

__all__ = ["simulate_batch", "vary"]

log = logging.getLogger("fdi")


def vary(
    cfg: Config,
    *,
    q0: np.ndarray | None = None,
    fault_value: np.ndarray | None = None,
    seed: int | None = None,
    robot: Robot | None = None,
) -> Config:
    """``cfg`` with another start posture q0 (n joint angles from the neutral
    configuration, as ``initial.q``), fault value (m,) or seed."""
    sim, obs, fault = cfg.simulation, cfg.observer, cfg.fault
    if q0 is not None:
        robot = robot or cfg.robot.build()
        q = robot.integrate(robot.neutral(), np.asarray(q0, dtype=float))
        sim = dataclasses.replace(sim, q0=q)
        d = obs.design
        lam, gamma = obs.Lambda, obs.Gamma
        if d.lambda_minimum is not None:
            lam = design_lambda(robot, q, d.lambda_minimum, sim.dt)
        if d.time_constant is not None:
            gamma = design_gamma(robot, q, lam[robot.nv :], d.time_constant, d.regularization)
        obs = dataclasses.replace(obs, Lambda=lam, Gamma=gamma)
    if fault_value is not None:
        if not hasattr(fault, "value"):
            raise FdiError(f"vary: a {fault.kind!r} fault has no value to vary")
        value = np.asarray(fault_value, dtype=float)
        fault = dataclasses.replace(fault, value=value)  # type: ignore[type-var]  # a record kind
    if seed is not None:
        sim = dataclasses.replace(sim, seed=int(seed))
    return dataclasses.replace(cfg, simulation=sim, observer=obs, fault=fault)


def simulate_batch(
    configs: Sequence[Config],
    scenarios: str | Sequence[str],
    *,
    ideal: bool = False,
    record: bool = False,
    workers: int | None = None,
    robots: dict[RobotSpec, Robot] | None = None,
) -> list[RunResult]:
    """Run each config (in its scenario: one for all, or one per config) on the compiled
    engine, ``workers`` threads at a time (default: the number of cores); with one worker,
    one run after the other on this thread.

    Runs whose arm the compiled kernels do not handle run one after the other on the
    reference engine (said once, in one line). record: keep the time series (memory grows
    with runs x samples); by default only the summaries. A KeyboardInterrupt stops every run
    where it is: the results are those runs so far, ``completed=False``.
    """
    names = [scenarios] * len(configs) if isinstance(scenarios, str) else list(scenarios)
    if len(names) != len(configs):
        raise FdiError(f"simulate_batch: {len(names)} scenarios for {len(configs)} configs")
    robots = {} if robots is None else robots
    setups: list[RunSetup] = []
    for cfg, name in zip(configs, names, strict=True):
        robot = robots.get(cfg.robot)
        if robot is None:
            robot = robots[cfg.robot] = cfg.robot.build()
        setups.append(build_run(cfg, name, ideal=ideal, robot=robot, record=record))
    warn_substeps(setups)
    serial = workers is not None and int(workers) <= 1
    compiled = [s for s in setups if s.engine == "compiled" and not serial]
    other = [s for s in setups if s.engine != "compiled" or serial]
    done = {id(s): True for s in setups}
    if compiled:
        done.update(_advance_together(compiled, workers))
    for s in other:
        try:
            done[id(s)] = execute(s)
        except SimulationError:
            done[id(s)] = False  # the result carries the error
    return [result(s, done[id(s)]) for s in setups]


def _advance_together(setups: list[RunSetup], workers: int | None) -> dict[int, bool]:
    """Advance the runs on ``workers`` threads, a chunk of samples per call, so that a
    KeyboardInterrupt in this thread stops every run between two chunks."""
    with compile_notice():  # compile (or load) the loop once, outside the timing
        advance(setups[0].run, 0)
    threads = max(1, min(int(workers or os.cpu_count() or 1), len(setups)))
    stop = threading.Event()

    def work(setup: RunSetup) -> None:
        R = setup.run
        steps = R.params.steps
        packed = pack(R)  # once: a chunk's call then passes its address
        while int(R.status[0]) < steps and R.status[1] == OK and not stop.is_set():
            advance_packed(packed, min(int(R.status[0]) + CHUNK, steps))

    start = time.perf_counter()
    completed = True
    with ThreadPoolExecutor(threads, thread_name_prefix="fdi-run") as pool:
        futures = [pool.submit(work, s) for s in setups]
        try:
            pending = set(futures)
            while pending:  # a timeout, so that Ctrl-C reaches this thread
                done, pending = wait(pending, timeout=0.1, return_when=FIRST_EXCEPTION)
                for f in done:
                    f.result()  # an error of the loop itself: raised here
        except KeyboardInterrupt:
            completed = False
            stop.set()
            wait(futures)  # each stops at the end of its chunk
    wall = time.perf_counter() - start
    for s in setups:
        s.wall = wall / len(setups)  # a batch's wall time, shared evenly among its runs
    return {id(s): completed and s.run.status[1] == OK for s in setups}
