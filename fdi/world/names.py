"""The names a plant is asked for by, with nothing heavy imported: a command's ``--help``
lists them without loading Pinocchio, numba or MuJoCo."""

from __future__ import annotations

__all__ = ["PLANT_ENGINES"]

PLANT_ENGINES = ("pinocchio", "mujoco")  # plant.engine: who integrates the true arm
