"""The names a plant is asked for by, with nothing heavy imported: a command's ``--help``
lists them without loading Pinocchio, numba or MuJoCo."""

from __future__ import annotations

__all__ = ["COULOMB_LAWS", "INTEGRATORS", "INTEGRATOR_NAMES", "PLANT_ENGINES"]

PLANT_ENGINES = ("pinocchio", "mujoco")  # plant.engine: who integrates the true arm
INTEGRATORS = ("rk4", "semi_implicit")  # plant.integrator: four evaluations a step, or one
INTEGRATOR_NAMES = {"rk4": "RK4", "semi_implicit": "semi-implicit Euler"}  # for messages
# plant.coulomb.law: MuJoCo's friction-loss constraint, or fdi's tanh (both plants)
COULOMB_LAWS = ("frictionloss", "tanh")
