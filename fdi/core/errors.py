"""The one error family of fdi: every failure a user can cause is an ``FdiError``."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DesignError",
    "FdiError",
    "LogError",
    "ModelError",
    "SimulationError",
]


class FdiError(Exception):
    """Base class of every error raised on purpose by fdi."""


class ConfigError(FdiError, ValueError):
    """A configuration value is missing, unknown, of the wrong type, shape or sign."""


class ModelError(FdiError, ValueError):
    """A robot model cannot be built: missing or malformed URDF, bad frame, bad task."""


class SimulationError(FdiError, RuntimeError):
    """The closed loop produced a non-finite state."""


class DesignError(FdiError, ValueError):
    """A gain design cannot be done as asked: a fault direction is not observable at the
    posture, or a time constant is not a positive number."""


class LogError(FdiError, ValueError):
    """A log cannot be read, or does not fit the arm: a missing column or topic, times
    that do not increase, an unknown format."""
