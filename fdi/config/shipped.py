"""The configs fdi ships, by name: ``fdi-sim --robot reyes_kelly``, or
``fdi.load_config("panda")``, from an installed wheel as from a clone.

A wheel carries ``configs/`` and ``robots/`` under ``fdi/shipped/`` (``setup.py`` copies
them at build time, keeping their layout, so a config's ``source: ../robots/...`` still
resolves); a clone, or an editable install, reads the repository's own ``configs/``. A
name is a bare word (no folder, no suffix) that is not an existing file: a path is always
taken as a path.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..core.errors import ConfigError

__all__ = ["resolve_config", "shipped_config_dirs", "shipped_names"]

_PACKAGE = Path(__file__).resolve().parents[1]


def shipped_config_dirs() -> list[Path]:
    """Where shipped configs are, first found first: the wheel's package data, then the
    repository fdi runs from (recognised by its paper URDF, not by a folder's name)."""
    dirs = [_PACKAGE / "shipped" / "configs"]
    repo = _PACKAGE.parent
    if (repo / "robots" / "reyes_kelly.urdf").is_file() and (repo / "pyproject.toml").is_file():
        dirs.append(repo / "configs")
    return [d for d in dirs if d.is_dir()]


def shipped_names() -> list[str]:
    """The names of the shipped experiment configs, sorted."""
    return sorted({p.stem for d in shipped_config_dirs() for p in d.glob("*.yaml")})


def resolve_config(path: str | os.PathLike[str]) -> Path:
    """``path`` as given, or the shipped config it names; a name no config has is a
    ConfigError listing the shipped ones."""
    p = Path(path)
    if p.exists() or p.suffix or len(p.parts) != 1:
        return p
    for folder in shipped_config_dirs():
        if (folder / f"{p}.yaml").is_file():
            return folder / f"{p}.yaml"
    raise ConfigError(
        f"config file not found: {str(p)!r}, nor a shipped config of that name (shipped: "
        f"{', '.join(shipped_names()) or 'none found'})"
    )
