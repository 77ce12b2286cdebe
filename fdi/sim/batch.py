"""Batches of runs on the compiled engine: many parameter sets in one compiled call, the
runs spread over threads.

``vary`` makes the config of one run from a base config and per-run values (posture,
fault, seed) without reading any file, designing the observer's gains again at a new
posture when the base config designs them. ``simulate_batch`` builds the runs and
advances them together. A run inside a batch is bit for bit the run alone: runs share
nothing writable, and nothing in the arithmetic depends on the batch or the threads.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Sequence

import numpy as np
from numba import get_num_threads, set_num_threads
from numba.typed import List

from ..core.errors import FdiError, SimulationError
from ..model.robot import Robot
from ..model.spec import RobotSpec
from ..observers.gains import design_gamma, design_lambda
from .checks import warn_substeps
from .compiled_engine import advance, advance_batch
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
    engine, ``workers`` threads at a time (default: numba's, the number of cores); with
    one worker, one run after the other on this thread, with no threaded loop to compile.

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
    runs = List()
    for s in setups:
        try:
            runs.append(s.run)
        except Exception as exc:  # numba refuses a run of another shape of record
            raise FdiError(
                "simulate_batch: every run of a batch needs as many observers as the first "
                f"({len(setups[0].run.params.observers)}); {exc}"
            ) from None
    advance(setups[0].run, 0)  # compile (or load) the single-run loop outside the timing
    steps = max(s.run.params.steps for s in setups)
    before = get_num_threads()
    if workers is not None:
        set_num_threads(max(1, min(int(workers), before)))
    start = time.perf_counter()
    completed = True
    try:
        k = 0
        while k < steps:
            k = min(k + CHUNK, steps)
            advance_batch(runs, k)
    except KeyboardInterrupt:
        completed = False
    finally:
        set_num_threads(before)
        wall = time.perf_counter() - start
    for s in setups:
        s.wall = wall / len(setups)  # a batch's wall time, shared evenly among its runs
    return {id(s): completed and s.run.status[1] == OK for s in setups}
