"""fdi: fault diagnosis and accommodation of force-sensor faults on robot manipulators.

The names below are imported on first use (PEP 562), so ``import fdi.observers.pi_observer`` in a
control loop loads the observer and what it needs, not the config or plotting layers.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import _legacy
from ._version import __version__

_legacy.install()  # fdi 0.2's flat module paths, for one release

if TYPE_CHECKING:
    from .campaign.runner import CampaignResult, campaign
    from .campaign.spec import CampaignSpec, load_campaign
    from .config.diagnosis import DiagnosisSetup, load_diagnosis_config, load_observer_config
    from .config.experiment import load_config
    from .control.accommodation import AccommodationConfig
    from .control.controller import ControllerConfig
    from .control.impedance_controller import ControlOutput, ImpedanceController
    from .control.impedance_filter import ImpedanceFilter
    from .control.null_space import NullSpaceGains, design_null_space
    from .control.potentials import QuadraticPotential, SaturatingPotential
    from .control.trajectory import Reference
    from .core.errors import (
        ConfigError,
        DesignError,
        FdiError,
        LogError,
        ModelError,
        SimulationError,
    )
    from .logs.diagnosis import Diagnosis, diagnose
    from .logs.files import from_series, read_log, write_log
    from .logs.rosbag import write_bag
    from .logs.schema import LogConfig, LogData, total_torque
    from .logs.setup_check import check_setup
    from .model.robot import Robot, Terms
    from .model.sensor import SensorConfig, SensorModel
    from .model.spec import RobotSpec, load_robot
    from .observers.estimates import ContactEstimate, Estimate
    from .observers.gains import (
        design_gamma,
        design_lambda,
        estimation_sensitivity,
        implied_time_constants,
    )
    from .observers.interface import Observer
    from .observers.momentum_observer import ContactObserver
    from .observers.pi_observer import FaultObserver
    from .observers.pi_params import ObserverConfig, StreamPolicy
    from .pipeline.diagnoser import Diagnoser, DiagnoserOutput
    from .sim.batch import simulate_batch, vary
    from .sim.detectability import minimum_detectable_bias
    from .sim.experiment import Config, SimulationConfig
    from .sim.metrics import Summary
    from .sim.run import RunResult
    from .sim.scenarios import simulate, simulate_all
    from .sim.setup import ENGINES, SCENARIOS
    from .world.contact import Contact
    from .world.pinocchio_plant import Plant
    from .world.plant_config import PlantConfig

# name -> the module of fdi that defines it
_EXPORTS: dict[str, str] = {
    "AccommodationConfig": "control.accommodation",
    "CampaignResult": "campaign.runner",
    "CampaignSpec": "campaign.spec",
    "Config": "sim.experiment",
    "ConfigError": "core.errors",
    "Contact": "world.contact",
    "ContactEstimate": "observers.estimates",
    "ContactObserver": "observers.momentum_observer",
    "Diagnoser": "pipeline.diagnoser",
    "DiagnoserOutput": "pipeline.diagnoser",
    "ControlOutput": "control.impedance_controller",
    "ControllerConfig": "control.controller",
    "DesignError": "core.errors",
    "Diagnosis": "logs.diagnosis",
    "DiagnosisSetup": "config.diagnosis",
    "ENGINES": "sim.setup",
    "Estimate": "observers.estimates",
    "FaultObserver": "observers.pi_observer",
    "FdiError": "core.errors",
    "ImpedanceController": "control.impedance_controller",
    "ImpedanceFilter": "control.impedance_filter",
    "LogConfig": "logs.schema",
    "LogData": "logs.schema",
    "LogError": "core.errors",
    "ModelError": "core.errors",
    "NullSpaceGains": "control.null_space",
    "Observer": "observers.interface",
    "ObserverConfig": "observers.pi_params",
    "Plant": "world.pinocchio_plant",
    "PlantConfig": "world.plant_config",
    "QuadraticPotential": "control.potentials",
    "Reference": "control.trajectory",
    "Robot": "model.robot",
    "RobotSpec": "model.spec",
    "RunResult": "sim.run",
    "SCENARIOS": "sim.setup",
    "SaturatingPotential": "control.potentials",
    "SensorConfig": "model.sensor",
    "SensorModel": "model.sensor",
    "SimulationConfig": "sim.experiment",
    "SimulationError": "core.errors",
    "StreamPolicy": "observers.pi_params",
    "Summary": "sim.metrics",
    "Terms": "model.robot",
    "campaign": "campaign.runner",
    "check_setup": "logs.setup_check",
    "design_gamma": "observers.gains",
    "design_lambda": "observers.gains",
    "design_null_space": "control.null_space",
    "diagnose": "logs.diagnosis",
    "estimation_sensitivity": "observers.gains",
    "from_series": "logs.files",
    "implied_time_constants": "observers.gains",
    "load_campaign": "campaign.spec",
    "load_config": "config.experiment",
    "load_diagnosis_config": "config.diagnosis",
    "load_observer_config": "config.diagnosis",
    "load_robot": "model.spec",
    "minimum_detectable_bias": "sim.detectability",
    "read_log": "logs.files",
    "simulate": "sim.scenarios",
    "simulate_all": "sim.scenarios",
    "simulate_batch": "sim.batch",
    "total_torque": "logs.schema",
    "vary": "sim.batch",
    "write_bag": "logs.rosbag",
    "write_log": "logs.files",
}

__all__ = [
    "ENGINES",
    "SCENARIOS",
    "AccommodationConfig",
    "CampaignResult",
    "CampaignSpec",
    "Config",
    "ConfigError",
    "Contact",
    "ContactEstimate",
    "ContactObserver",
    "ControlOutput",
    "ControllerConfig",
    "DesignError",
    "Diagnoser",
    "DiagnoserOutput",
    "Diagnosis",
    "DiagnosisSetup",
    "Estimate",
    "FaultObserver",
    "FdiError",
    "ImpedanceController",
    "ImpedanceFilter",
    "LogConfig",
    "LogData",
    "LogError",
    "ModelError",
    "NullSpaceGains",
    "Observer",
    "ObserverConfig",
    "Plant",
    "PlantConfig",
    "QuadraticPotential",
    "Reference",
    "Robot",
    "RobotSpec",
    "RunResult",
    "SaturatingPotential",
    "SensorConfig",
    "SensorModel",
    "SimulationConfig",
    "SimulationError",
    "StreamPolicy",
    "Summary",
    "Terms",
    "__version__",
    "campaign",
    "check_setup",
    "design_gamma",
    "design_lambda",
    "design_null_space",
    "diagnose",
    "estimation_sensitivity",
    "from_series",
    "implied_time_constants",
    "load_campaign",
    "load_config",
    "load_diagnosis_config",
    "load_observer_config",
    "load_robot",
    "minimum_detectable_bias",
    "read_log",
    "simulate",
    "simulate_all",
    "simulate_batch",
    "total_torque",
    "vary",
    "write_bag",
    "write_log",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fdi' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
