"""The names a run is asked for by, with nothing heavy imported: a command's ``--help``
lists them without loading Pinocchio or numba."""

from __future__ import annotations

__all__ = ["ENGINES", "SCENARIOS"]

SCENARIOS = ("healthy", "fault", "accommodated")
ENGINES = ("compiled", "reference")
