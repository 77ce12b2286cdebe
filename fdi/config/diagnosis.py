"""The config of a diagnosis without a simulation: a real arm's ``robot``, ``observer``,
``sensor``, ``log`` and ``momentum_observer`` sections, as ``fdi-diagnose`` reads them
(docs/integrators.md). Each section is parsed by its part's record, as in an experiment.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from ..core.errors import ConfigError, FdiError
from ..core.schema import Section
from ..io.yaml import read_mapping_file
from ..logs.schema import LogConfig
from ..model.robot import Robot
from ..model.sensor import SensorConfig, SensorModel
from ..model.spec import RobotSpec
from ..observers.momentum_params import MomentumConfig, parse_momentum
from ..observers.pi_config import observer_alone, observer_period
from ..observers.pi_params import ObserverConfig

__all__ = ["DiagnosisSetup", "load_diagnosis_config", "load_observer_config"]


class DiagnosisSetup(NamedTuple):
    """What ``fdi-diagnose`` reads from a config."""

    robot: Robot
    observer: ObserverConfig
    sensor: SensorConfig
    log: LogConfig
    momentum: MomentumConfig | None = None  # sensor fault or contact (docs/contact.md)
    spec: RobotSpec | None = None  # how the arm was built (its URDF is an input)


# the top-level sections of a config: an observer-only one has the first four
_OBSERVER_SECTIONS = ("robot", "observer", "sensor", "log", "momentum_observer")
_EXPERIMENT_SECTIONS = (
    "plant",
    "controller",
    "accommodation",
    "interaction",
    "trajectory",
    "initial",
    "fault",
    "simulation",
    "output",
    "contact",
)


def load_observer_config(
    path: str | os.PathLike[str], overrides: Sequence[str] = ()
) -> tuple[Robot, ObserverConfig]:
    """An observer from a config's ``robot`` and ``observer`` sections alone (a config for
    a real arm needs nothing about simulation). Designed gains are designed at
    ``observer.posture`` (n angles), or, in a full experiment, at ``initial.q``; at the
    period ``observer.period`` [s] (default: ``simulation.dt``, else 1 ms)."""
    setup = load_diagnosis_config(path, overrides)
    return setup.robot, setup.observer


def _declared_period(top: Section) -> float | None:
    """The observer's declared period [s] (``observer.period``, else ``simulation.dt``), or
    None when the config declares none: a log's nominal clock then takes the stamps'
    median period."""
    obs = top.raw("observer") or {}
    if "period" in obs or "dt" in (top.data.get("simulation") or {}):
        return observer_period(top)
    return None


def load_diagnosis_config(
    path: str | os.PathLike[str], overrides: Sequence[str] = ()
) -> DiagnosisSetup:
    """What diagnosing a log needs: the ``robot``, ``observer``, ``sensor`` and ``log``
    sections (the last two optional). A full experiment config is accepted too (its
    simulation sections are not read); any other top-level key is refused."""
    p = Path(path)
    data = read_mapping_file(p, overrides)
    unknown = sorted(set(data) - set(_OBSERVER_SECTIONS) - set(_EXPERIMENT_SECTIONS))
    if unknown:
        raise ConfigError(
            f"{unknown[0]}: unknown section; an observer config has "
            f"{', '.join(_OBSERVER_SECTIONS)} (an experiment config also "
            f"{', '.join(_EXPERIMENT_SECTIONS)})"
        )
    top = Section(data, "", p.parent.resolve())
    spec = RobotSpec.parse(top.section("robot"))
    robot = spec.build_checked()
    observer = observer_alone(top, robot)
    sensor = SensorConfig.parse(top.section("sensor", required=False))
    try:
        SensorModel(robot, sensor)
    except FdiError as exc:
        raise ConfigError(str(exc)) from None
    log = LogConfig.parse(top.section("log", required=False), _declared_period(top))
    u = observer.uncertainty
    momentum = parse_momentum(
        top.section("momentum_observer", required=False),
        robot,
        u,
    )
    return DiagnosisSetup(robot, observer, sensor, log, momentum, spec)
