"""The whole experiment as one record: ``Config``, with its simulation and output settings.

A config holds the records of each part (the arm, the plant, the controller, the
observers, the accommodation, the interaction, the trajectory, the fault, a contact),
each defined beside the part it configures; ``fdi.config`` reads them from YAML. Records
are ``fdi.core.frozen.record``: frozen, compared and hashed by value, read-only after
pickling, so a config can be a dictionary key and cross process boundaries. The parts'
records are imported for type checking only: at run time this module imports only numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..core.bounds import check_horizon
from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.series import layout

if TYPE_CHECKING:
    from ..control.accommodation import AccommodationConfig
    from ..control.controller import ControllerConfig
    from ..control.trajectory import Trajectory
    from ..core.schema import Section
    from ..model.robot import Robot
    from ..model.spec import RobotSpec
    from ..observers.momentum_params import MomentumConfig
    from ..observers.pi_params import ObserverConfig
    from ..world.contact import Contact
    from ..world.faults import Fault
    from ..world.interaction import Interaction
    from ..world.plant_config import PlantConfig

__all__ = ["Config", "OutputConfig", "SimulationConfig"]


@record
class SimulationConfig:
    """dt: control period [s]; horizon [s]; seed of every random draw; q0 (nq,), v0 (n,)."""

    dt: float
    horizon: float
    seed: int
    q0: np.ndarray  # (nq,)
    v0: np.ndarray  # (n,)

    @property
    def steps(self) -> int:
        """Samples of a run: t = 0, dt, ..., horizon."""
        return round(self.horizon / self.dt) + 1

    @classmethod
    def parse(cls, sec: Section, init: Section, robot: Robot) -> SimulationConfig:
        """The ``simulation`` and ``initial`` sections for ``robot``, within the bounds on
        what a run may ask for (``fdi.core.bounds``)."""
        dt = sec.number("dt", positive=True)
        horizon = sec.number("horizon", positive=True)
        if horizon < dt:
            raise ConfigError(f"{sec.key('horizon')}: got {horizon}, expected at least dt = {dt}")
        check_horizon(dt, horizon, layout(robot.nq, robot.nv, robot.m).columns)
        angles = init.vector("q", robot.nv, broadcast=False)
        cfg = cls(
            dt=dt,
            horizon=horizon,
            seed=sec.integer("seed", 0),
            q0=robot.integrate(robot.neutral(), np.array(angles)),
            v0=init.vector("v", robot.nv, 0.0),
        )
        init.done()
        sec.done()
        return cfg


@record
class OutputConfig:
    """dir: default output folder (None: runs/<config name>); plots: write the figures."""

    dir: str | None = None
    plots: bool = True

    @classmethod
    def parse(cls, sec: Section) -> OutputConfig:
        """The ``output`` section (checked for unknown keys by the caller, last)."""
        return cls(sec.string("dir", None), sec.boolean("plots", True))


@record
class Config:
    """A whole experiment. name: the config file's stem; path: the file it came from."""

    name: str
    path: str | None
    robot: RobotSpec
    plant: PlantConfig
    controller: ControllerConfig
    observer: ObserverConfig
    accommodation: AccommodationConfig
    interaction: Interaction
    trajectory: Trajectory
    fault: Fault
    simulation: SimulationConfig
    output: OutputConfig
    n: int
    m: int
    contact: Contact | None = None  # a person touching the arm away from the sensor
    momentum: MomentumConfig | None = None  # the momentum observer and the contact diagnosis
