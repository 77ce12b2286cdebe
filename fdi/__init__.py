"""fdi: fault diagnosis and accommodation of force-sensor faults on robot manipulators."""

from __future__ import annotations

from .config import Config, load_config
from .controller import (
    ControlOutput,
    ImpedanceController,
    ImpedanceFilter,
    QuadraticPotential,
    SaturatingPotential,
)
from .errors import ConfigError, FdiError, ModelError
from .gains import design_gamma, design_lambda, estimation_sensitivity, implied_time_constants
from .observer import Estimate, FaultObserver
from .plant import Plant
from .robot import Robot, Terms, load_robot
from .sim import SCENARIOS, RunResult, SimulationError, simulate, simulate_all

__version__ = "0.1.0"

__all__ = [
    "SCENARIOS",
    "Config",
    "ConfigError",
    "ControlOutput",
    "Estimate",
    "FaultObserver",
    "FdiError",
    "ImpedanceController",
    "ImpedanceFilter",
    "ModelError",
    "Plant",
    "QuadraticPotential",
    "Robot",
    "RunResult",
    "SaturatingPotential",
    "SimulationError",
    "Terms",
    "__version__",
    "design_gamma",
    "design_lambda",
    "estimation_sensitivity",
    "implied_time_constants",
    "load_config",
    "load_robot",
    "simulate",
    "simulate_all",
]
