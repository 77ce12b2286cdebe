"""fdi: fault diagnosis and accommodation of force-sensor faults on robot manipulators.

The names below are imported on first use (PEP 562), so ``import fdi.observer`` in a
control loop loads the observer and what it needs, not the config or plotting layers.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

if TYPE_CHECKING:
    from .batch import simulate_batch, vary
    from .campaign_spec import CampaignSpec, load_campaign
    from .campaigns import CampaignResult, campaign
    from .config import load_config
    from .contact import Contact
    from .contact_observer import ContactEstimate, ContactObserver
    from .controller import ControlOutput, ImpedanceController, ImpedanceFilter
    from .detectability import minimum_detectable_bias
    from .diagnosis import Diagnosis, diagnose
    from .errors import ConfigError, DesignError, FdiError, LogError, ModelError, SimulationError
    from .gains import (
        NullSpaceGains,
        design_gamma,
        design_lambda,
        design_null_space,
        estimation_sensitivity,
        implied_time_constants,
    )
    from .log_schema import LogConfig, LogData, total_torque
    from .logs import from_series, read_log, write_log
    from .metrics import Summary
    from .observer import Estimate, FaultObserver, Observer
    from .observer_config import DiagnosisSetup, load_diagnosis_config, load_observer_config
    from .plant import Plant
    from .potentials import QuadraticPotential, SaturatingPotential
    from .records import (
        AccommodationConfig,
        Config,
        ControllerConfig,
        ObserverConfig,
        PlantConfig,
        SimulationConfig,
        StreamPolicy,
    )
    from .robot import Robot, Terms
    from .robot_spec import RobotSpec, load_robot
    from .rosbag import write_bag
    from .sensor import SensorConfig, SensorModel
    from .sim import ENGINES, SCENARIOS, RunResult, simulate, simulate_all
    from .trajectory import Reference

# name -> the module of fdi that defines it
_EXPORTS: dict[str, str] = {
    **dict.fromkeys(["simulate_batch", "vary"], "batch"),
    **dict.fromkeys(["CampaignSpec", "load_campaign"], "campaign_spec"),
    **dict.fromkeys(["CampaignResult", "campaign"], "campaigns"),
    **dict.fromkeys(["load_config"], "config"),
    **dict.fromkeys(
        ["DiagnosisSetup", "load_diagnosis_config", "load_observer_config"], "observer_config"
    ),
    **dict.fromkeys(["Diagnosis", "diagnose"], "diagnosis"),
    **dict.fromkeys(["Contact"], "contact"),
    **dict.fromkeys(["ContactEstimate", "ContactObserver"], "contact_observer"),
    **dict.fromkeys(["minimum_detectable_bias"], "detectability"),
    **dict.fromkeys(["ControlOutput", "ImpedanceController", "ImpedanceFilter"], "controller"),
    **dict.fromkeys(
        ["ConfigError", "DesignError", "FdiError", "LogError", "ModelError", "SimulationError"],
        "errors",
    ),
    **dict.fromkeys(
        [
            "NullSpaceGains",
            "design_gamma",
            "design_lambda",
            "design_null_space",
            "estimation_sensitivity",
            "implied_time_constants",
        ],
        "gains",
    ),
    **dict.fromkeys(["LogConfig", "LogData", "total_torque"], "log_schema"),
    **dict.fromkeys(["from_series", "read_log", "write_log"], "logs"),
    **dict.fromkeys(["Summary"], "metrics"),
    **dict.fromkeys(["Estimate", "FaultObserver", "Observer"], "observer"),
    **dict.fromkeys(["Plant"], "plant"),
    **dict.fromkeys(["QuadraticPotential", "SaturatingPotential"], "potentials"),
    **dict.fromkeys(
        [
            "AccommodationConfig",
            "Config",
            "ControllerConfig",
            "ObserverConfig",
            "PlantConfig",
            "SimulationConfig",
            "StreamPolicy",
        ],
        "records",
    ),
    **dict.fromkeys(["Robot", "Terms"], "robot"),
    **dict.fromkeys(["RobotSpec", "load_robot"], "robot_spec"),
    **dict.fromkeys(["write_bag"], "rosbag"),
    **dict.fromkeys(["SensorConfig", "SensorModel"], "sensor"),
    **dict.fromkeys(["ENGINES", "SCENARIOS", "RunResult", "simulate", "simulate_all"], "sim"),
    **dict.fromkeys(["Reference"], "trajectory"),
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
