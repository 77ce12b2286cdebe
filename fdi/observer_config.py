"""The config of an observer without a simulation: a real arm's ``robot``, ``observer``,
``sensor`` and ``log`` sections, as ``FaultObserver.from_config`` and ``fdi-diagnose``
read them (docs/integrators.md). The sections themselves are parsed as in ``fdi.config``.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from .config import apply_override, build_robot, parse_observer, read_config
from .errors import ConfigError, FdiError
from .log_schema import LogConfig
from .momentum import MomentumConfig, parse_momentum
from .records import ObserverConfig
from .robot import Robot
from .robot_spec import RobotSpec
from .schema import Section
from .sensor import SensorConfig, SensorModel

__all__ = ["DiagnosisSetup", "load_diagnosis_config", "load_observer_config"]


class DiagnosisSetup(NamedTuple):
    """What ``fdi-diagnose`` reads from a config."""

    robot: Robot
    observer: ObserverConfig
    sensor: SensorConfig
    log: LogConfig
    momentum: MomentumConfig | None = None  # sensor fault or contact (docs/contact.md)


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


def load_diagnosis_config(
    path: str | os.PathLike[str], overrides: Sequence[str] = ()
) -> DiagnosisSetup:
    """What diagnosing a log needs: the ``robot``, ``observer``, ``sensor`` and ``log``
    sections (the last two optional). A full experiment config is accepted too (its
    simulation sections are not read); any other top-level key is refused."""
    p = Path(path)
    data = copy.deepcopy(read_config(p))
    for item in overrides:
        apply_override(data, item)
    unknown = sorted(set(data) - set(_OBSERVER_SECTIONS) - set(_EXPERIMENT_SECTIONS))
    if unknown:
        raise ConfigError(
            f"{unknown[0]}: unknown section; an observer config has "
            f"{', '.join(_OBSERVER_SECTIONS)} (an experiment config also "
            f"{', '.join(_EXPERIMENT_SECTIONS)})"
        )
    top = Section(data, "", p.parent.resolve())
    robot = build_robot(RobotSpec.parse(top.section("robot")))
    obs = dict(top.raw("observer") or {})
    posture = obs.pop("posture", (data.get("initial") or {}).get("q"))
    period = obs.pop("period", (data.get("simulation") or {}).get("dt", 1.0e-3))
    extra = Section({"posture": posture, "period": period}, "observer", top.base)
    q0 = robot.neutral()
    if posture is not None:
        q0 = robot.integrate(robot.neutral(), extra.vector("posture", robot.nv, broadcast=False))
    dt = extra.number("period", positive=True)
    observer = parse_observer(Section(obs, "observer", top.base), robot, q0, dt)
    sensor = SensorConfig.parse(top.section("sensor", required=False))
    try:
        SensorModel(robot, sensor)
    except FdiError as exc:
        raise ConfigError(str(exc)) from None
    log = LogConfig.parse(top.section("log", required=False))
    u = observer.uncertainty
    momentum = parse_momentum(
        top.section("momentum_observer", required=False),
        robot,
        (u.torque_bound, u.mass_error, u.force_rate, u.velocity_noise),
    )
    return DiagnosisSetup(robot, observer, sensor, log, momentum)
