"""An experiment config file read into a ``Config``: YAML once, then each section by the
record of the part it configures.

Each part's record parses its own section (``PlantConfig.parse``, ``ControllerConfig.parse``,
``fdi.observers.pi_config.parse_observer``, the kinds through their registries, ...), so a
part can be built from a config alone (``FaultObserver.from_config``); this module reads
the file, applies ``--set`` overrides and assembles the sections in order. Shapes are
checked against the arm: ``n`` is the robot's nv and ``m`` its task dimension, so reading
a config builds the robot model once. Every section and key is documented in
docs/config.md.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..control.accommodation import AccommodationConfig
from ..control.controller import ControllerConfig
from ..control.trajectory import TRAJECTORIES
from ..core.schema import Section
from ..io.yaml import read_mapping_file
from ..model.spec import RobotSpec
from ..observers.momentum_params import parse_momentum
from ..observers.pi_config import parse_observer
from ..sim.experiment import Config, OutputConfig, SimulationConfig
from ..world.contact import parse_contact
from ..world.faults import FAULTS
from ..world.interaction import INTERACTIONS
from ..world.plant_config import PlantConfig
from .shipped import resolve_config

__all__ = ["load_config", "parse_config"]


def parse_config(data: Any, *, name: str = "config", base: Path | None = None) -> Config:
    """Validate an already-parsed mapping (as from YAML) into a Config."""
    top = Section(data, "", base)
    spec = RobotSpec.parse(top.section("robot"))
    robot = spec.build_checked()
    n, m = robot.nv, robot.m
    dims = robot.dims
    out = top.section("output", required=False)
    trajectory = TRAJECTORIES.parse(top.section("trajectory", required=False), dims, "hold")
    simulation = SimulationConfig.parse(top.section("simulation"), top.section("initial"), robot)
    cfg = Config(
        name=name,
        path=None,
        robot=spec,
        plant=PlantConfig.parse(top.section("plant", required=False), n, m),
        controller=ControllerConfig.parse(top.section("controller"), robot),
        observer=parse_observer(top.section("observer"), robot, simulation.q0, simulation.dt),
        accommodation=AccommodationConfig.parse(top.section("accommodation", required=False)),
        interaction=INTERACTIONS.parse(top.section("interaction"), dims),
        trajectory=trajectory,
        fault=FAULTS.parse(top.section("fault"), dims),
        simulation=simulation,
        output=OutputConfig.parse(out),
        n=n,
        m=m,
        contact=parse_contact(top.section("contact", required=False), robot),
    )
    u = cfg.observer.uncertainty
    cfg = replace(
        cfg,
        momentum=parse_momentum(
            top.section("momentum_observer", required=False),
            robot,
            u,
        ),
    )
    out.done()
    top.done()
    return cfg


def load_config(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Config:
    """Read, override (``key.path=value`` strings) and validate a YAML config file, or the
    shipped config a bare name names (``"reyes_kelly"``, ``fdi.config.shipped``)."""
    p = resolve_config(path)
    data = read_mapping_file(p, overrides)
    cfg = parse_config(data, name=p.stem, base=p.parent.resolve())
    return replace(cfg, path=str(p))
