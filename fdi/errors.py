"""The one error family of fdi: every failure a user can cause is an ``FdiError``."""

from __future__ import annotations

__all__ = ["ConfigError", "FdiError", "ModelError"]


class FdiError(Exception):
    """Base class of every error raised on purpose by fdi."""


class ConfigError(FdiError, ValueError):
    """A configuration value is missing, unknown, of the wrong type, shape or sign."""


class ModelError(FdiError, ValueError):
    """A robot model cannot be built: missing or malformed URDF, bad frame, bad task."""
