"""The module paths of fdi 0.2 (one flat package), kept for one release: importing one, or
reading a moved name from ``fdi.config``, ``fdi.logs``, ``fdi.sim`` or ``fdi.cli`` (which
were modules and are packages now), works and warns with the new path. Removed in 0.4.

``MOVED`` is the whole map: old module -> (where its names went, the names that went
elsewhere). docs/architecture.md has the new tree.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from collections.abc import Sequence
from typing import Any

__all__ = ["MOVED", "install", "package_attribute"]

MOVED: dict[str, tuple[str, dict[str, str]]] = {
    "_entry": ("cli.entry", {}),
    "_jit": ("core.jit", {}),
    "_record": ("core.frozen", {}),
    "accommodation": ("control.accommodation", {}),
    "batch": ("sim.batch", {}),
    "campaign_chunks": ("campaign.chunks", {}),
    "campaign_cli": ("cli.campaign", {}),
    "campaign_plots": ("campaign.figures", {}),
    "campaign_report": ("campaign.report", {}),
    "campaign_spec": ("campaign.spec", {}),
    "campaign_store": ("campaign.store", {}),
    "campaigns": ("campaign.runner", {}),
    "catalog": ("cli.catalog", {}),
    "cli": ("cli.sim", {"robots_main": "cli.robots:main"}),
    "clock": ("core.clock", {}),
    "config": (
        "config.experiment",
        {
            "apply_override": "io.yaml",
            "parse_observer": "observers.pi_config",
            "read_config": "io.yaml:read_mapping_file",
            "set_key": "io.yaml",
        },
    ),
    "console": ("cli.console", {}),
    "contact": ("world.contact", {}),
    "contact_observer": ("observers.momentum_observer", {}),
    "control_loop": ("sim.loop", {}),
    "controller": (
        "control.controller",
        {
            "ControlOutput": "control.impedance_controller",
            "ImpedanceController": "control.impedance_controller",
            "ImpedanceFilter": "control.impedance_filter",
        },
    ),
    "detectability": ("sim.detectability", {}),
    "diagnose_cli": ("cli.diagnose", {}),
    "diagnosis": ("logs.diagnosis", {}),
    "diagnosis_plots": ("figures.diagnosis", {}),
    "discrimination": ("observers.discrimination", {}),
    "engine": ("sim.compiled_engine", {}),
    "errors": ("core.errors", {}),
    "faults": ("world.faults", {}),
    "gains": (
        "observers.gains",
        {"NullSpaceGains": "control.null_space", "design_null_space": "control.null_space"},
    ),
    "init_cli": ("cli.init", {}),
    "init_config": ("config.generate", {}),
    "interaction": ("world.interaction", {}),
    "kinds": ("core.kinds", {}),
    "limits": ("core.bounds", {}),
    "linalg": ("core.linalg", {}),
    "log_schema": ("logs.schema", {}),
    "logs": ("logs.files", {}),
    "metrics": ("sim.metrics", {}),
    "momentum": ("observers.momentum_params", {"momentum_step": "observers.momentum_kernel"}),
    "observer": ("observers.pi_observer", {"Observer": "observers.interface"}),
    "observer_config": ("config.diagnosis", {}),
    "observer_kernel": ("observers.pi_kernel", {}),
    "observer_state": ("observers.pi_params", {}),
    "plant": (
        "world.plant",
        {
            "Plant": "world.pinocchio_plant",
            "RK4_LIMIT": "model.stiffness",
            "Stiffness": "model.stiffness",
            "declared_stiffness": "model.stiffness",
            "stiffness": "world.plant:plant_stiffness",
        },
    ),
    "plots": (
        "figures.paper",
        {
            "axes_or_new": "figures.axes",
            "residual_lines": "figures.axes",
            "save_png": "figures.axes",
        },
    ),
    "posture": ("model.posture", {}),
    "potentials": ("control.potentials", {}),
    "projection": ("observers.projection", {}),
    "records": (
        "sim.experiment",
        {
            "AccommodationConfig": "control.accommodation",
            "AlarmPolicy": "observers.pi_params",
            "ControllerConfig": "control.controller",
            "GainDesign": "observers.pi_params",
            "ObserverConfig": "observers.pi_params",
            "PlantConfig": "world.plant",
            "StreamPolicy": "observers.pi_params",
            "Uncertainty": "observers.pi_params",
            "frozen_array": "core.frozen",
            "record": "core.frozen",
        },
    ),
    "reference": ("sim.pinocchio_engine", {}),
    "results": ("io.atomic", {}),
    "rigid_body": ("model.rigid_body", {}),
    "robot": ("model.robot", {}),
    "robot_data": ("model.robot_data", {}),
    "robot_spec": ("model.spec", {}),
    "rosbag": ("logs.rosbag", {}),
    "run": ("sim.run", {}),
    "run_checks": ("sim.checks", {}),
    "run_folder": ("io.run_folder", {}),
    "run_warnings": ("sim.checks", {}),
    "schema": ("core.schema", {}),
    "sensor": ("model.sensor", {}),
    "series": ("core.series", {}),
    "sim": (
        "sim.scenarios",
        {
            "ENGINES": "sim.setup",
            "ObserverOutcome": "sim.run",
            "RunResult": "sim.run",
            "RunSetup": "sim.run",
            "SCENARIOS": "sim.setup",
            "build_run": "sim.setup",
            "choose_engine": "sim.setup",
            "ideal_observer": "sim.setup",
            "warn_substeps": "sim.checks",
        },
    ),
    "spatial": ("model.spatial", {}),
    "stream_kernel": ("observers.pi_kernel", {}),
    "thresholds": ("observers.thresholds", {}),
    "trajectory": ("control.trajectory", {}),
    "urdf": ("model.urdf", {}),
    "yamlio": ("io.yaml", {}),
}
# the old modules whose names are now packages: their names are read from the package
PACKAGES = ("cli", "config", "logs", "sim")


def _where(old: str, name: str) -> tuple[str, str]:
    """(new module, new name) of ``name`` of the old module ``old``."""
    default, moved = MOVED[old]
    target = moved.get(name, default)
    module, _, new_name = target.partition(":")
    return f"fdi.{module}", new_name or name


def _resolve(old: str, name: str) -> Any:
    module, new_name = _where(old, name)
    try:
        return getattr(importlib.import_module(module), new_name)
    except AttributeError:
        raise AttributeError(f"module 'fdi.{old}' has no attribute {name!r}") from None


def _warn(what: str, new: str, stacklevel: int) -> None:
    warnings.warn(
        f"{what} is deprecated since fdi 0.3 and will be removed in 0.4: use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def package_attribute(package: str, name: str) -> Any:
    """A name of the old module ``package`` (one of ``PACKAGES``), read from the package of
    that name: it works and warns. Called by the packages' ``__getattr__``."""
    old = package.removeprefix("fdi.")
    if name.startswith("__") or name not in _names(old):
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    module, new_name = _where(old, name)
    _warn(f"{package}.{name}", f"{module}.{new_name}", stacklevel=4)
    return _resolve(old, name)


def _names(old: str) -> set[str]:
    """The public names the old module had: its new module's, and those that moved out."""
    default, moved = MOVED[old]
    mod = importlib.import_module(f"fdi.{default}")
    return set(getattr(mod, "__all__", ())) | set(moved)


class _LegacyModule(types.ModuleType):
    """An old module: every attribute is read from where it moved."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return _resolve(self.__name__.removeprefix("fdi."), name)

    def __dir__(self) -> list[str]:
        return sorted(_names(self.__name__.removeprefix("fdi.")))


class _Loader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        return _LegacyModule(spec.name)

    def exec_module(self, module: types.ModuleType) -> None:
        old = module.__name__.removeprefix("fdi.")
        _warn(f"the module {module.__name__}", f"fdi.{MOVED[old][0]}", stacklevel=2)


class _Finder(importlib.abc.MetaPathFinder):
    """Finds the old module paths (those that are not packages now)."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        old = fullname.removeprefix("fdi.")
        if fullname.startswith("fdi.") and old in MOVED and old not in PACKAGES:
            return importlib.machinery.ModuleSpec(fullname, _Loader())
        return None


def install() -> None:
    """Put the finder of the old paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
