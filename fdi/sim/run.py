"""One run: the plain arrays an engine needs and changes (``Run``), what the engines need
besides them (``RunSetup``), and what a finished run gives (``RunResult``).

``fdi.sim.setup.build_run`` makes a ``RunSetup`` from a config and a scenario; the
compiled engine (``fdi.sim.compiled_engine``) and the Pinocchio engine
(``fdi.sim.pinocchio_engine``) advance its ``Run`` in place, and ``status`` says how far
they got and how it ended.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from ..core.series import Layout
from ..model.robot import Robot
from ..model.spatial import RigidBody, RigidBodyWork, Terms
from ..model.stiffness import Stiffness
from ..world.plant import PlantParams, PlantWork
from .experiment import Config
from .loop import LoopParams, LoopState
from .metrics import Summary

__all__ = [
    "NON_FINITE",
    "OK",
    "SINGULAR_MASS",
    "ObserverOutcome",
    "Run",
    "RunResult",
    "RunSetup",
]

# Run.status: [next sample, outcome, time of the failure [s], |tau| max at it]
OK, NON_FINITE, SINGULAR_MASS = 0, 1, 2


class Run(NamedTuple):
    """Everything one run needs and changes, as arrays."""

    # the compiled arrays; None on the reference engine, whose model is Pinocchio's
    rb: RigidBody | None  # the nominal model (the controller's and observers')
    work: RigidBodyWork | None
    terms: Terms  # at the measured state
    rb_plant: RigidBody | None  # the true arm
    work_plant: RigidBodyWork | None
    terms_plant: Terms
    plant: PlantParams
    plant_work: PlantWork
    params: LoopParams
    state: LoopState
    q: np.ndarray  # (nq,) the plant's state
    v: np.ndarray  # (n,)
    v_meas: np.ndarray  # (n,)
    q_prev: np.ndarray  # (nq,)
    dq: np.ndarray  # (n,)
    dq_posture: np.ndarray  # (n,)
    posture: np.ndarray  # (nq,) the null-space target
    force_noise: np.ndarray  # (steps or 0, m) standard normals
    velocity_noise: np.ndarray  # (steps or 0, n)
    fault_noise: np.ndarray  # (steps or 0, m)
    rec: np.ndarray  # (steps or 0, columns)
    status: np.ndarray  # (4,)


@dataclasses.dataclass
class RunSetup:
    """One run, ready to advance: its arrays and what the engines need besides them."""

    cfg: Config
    scenario: str
    engine: str
    robot: Robot  # the nominal arm
    plant_robot: Robot  # the true arm
    run: Run
    layout: Layout
    stiffness: Stiffness  # the plant's stiffest joint at the start
    too_few_substeps: bool  # the config's substeps are below what that joint needs
    wall: float = 0.0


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
