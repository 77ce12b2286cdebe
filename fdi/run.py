"""The arrays of one run: everything an engine needs and changes, as plain arrays.

``fdi.sim.build_run`` makes one from a config and a scenario; the compiled engine
(``fdi.engine``) and the reference engine (``fdi.reference``) advance it in place, and
``status`` says how far they got and how it ended.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from .control_loop import LoopParams, LoopState
from .plant import PlantParams, PlantWork, Stiffness
from .records import Config
from .robot import Robot
from .series import Layout
from .spatial import RigidBody, RigidBodyWork, Terms

__all__ = ["NON_FINITE", "OK", "SINGULAR_MASS", "Run", "RunSetup"]

# Run.status: [next sample, outcome, time of the failure [s], |tau| max at it]
OK, NON_FINITE, SINGULAR_MASS = 0, 1, 2


class Run(NamedTuple):
    """Everything one run needs and changes, as arrays."""

    rb: RigidBody  # the nominal model (the controller's and observers')
    work: RigidBodyWork
    terms: Terms  # at the measured state
    rb_plant: RigidBody  # the true arm
    work_plant: RigidBodyWork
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
