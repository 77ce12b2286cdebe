"""The plant keys that only MuJoCo reads: a user's MJCF, its joint map and collisions.

Read with the rest of the ``plant`` section (``fdi.world.plant_config.PlantConfig``) but kept
here, since they describe a MuJoCo model and mean nothing to fdi's own plant: each is refused
unless ``plant.engine: mujoco``. Nothing here imports ``mujoco``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.errors import ConfigError
from ..core.schema import format_value

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["MujocoModelConfig"]


@dataclass(frozen=True)
class MujocoModelConfig:
    """The MuJoCo model of the true arm.

    mjcf: a user's MJCF of the arm (for example MuJoCo Menagerie's), its actuators turned
        off, its own inertials, damping, friction loss, armature and limits kept; None for
        the MJCF fdi writes from the URDF (``fdi.world.mujoco_model.mjcf``).
    joint_map: (MJCF joint, URDF joint) pairs; empty maps each URDF joint to the MJCF
        joint of the same name. MJCF joints left out (a gripper's fingers) are welded.
    collisions: the MJCF's contacts (its geometry with itself and the world) act; off,
        nothing collides. Only a user's MJCF has geometry.
    """

    mjcf: Path | None = None
    joint_map: tuple[tuple[str, str], ...] = ()
    collisions: bool = False

    @classmethod
    def parse(cls, sec: Section, engine: str) -> MujocoModelConfig:
        """The keys ``mjcf``, ``joint_map`` and ``collisions`` of the plant section ``sec``."""
        text = sec.string("mjcf", None)
        raw_map = sec.raw("joint_map", None)
        collisions = sec.boolean("collisions", False)
        given = [k for k, v in (("mjcf", text), ("joint_map", raw_map)) if v is not None]
        given += ["collisions"] if collisions else []
        if engine != "mujoco" and given:
            raise ConfigError(
                f"{sec.key(given[0])}: a key of a MuJoCo model, expected plant.engine: mujoco "
                f"(got plant.engine: {engine})"
            )
        if text is None:
            for key, value in (("joint_map", raw_map), ("collisions", collisions)):
                if value:
                    raise ConfigError(
                        f"{sec.key(key)}: needs plant.mjcf (the MJCF fdi writes from the URDF "
                        "has its joints' names and no geometry)"
                    )
            return cls()
        path = Path(text)
        if not path.is_absolute() and sec.base is not None:
            path = sec.base / path
        if not path.is_file():
            raise ConfigError(f"{sec.key('mjcf')}: {str(path)!r} is not a file")
        pairs: tuple[tuple[str, str], ...] = ()
        if raw_map is not None:
            if not isinstance(raw_map, dict) or not raw_map:
                raise ConfigError(
                    f"{sec.key('joint_map')}: got {format_value(raw_map)}, expected a mapping "
                    "of MJCF joint names to URDF joint names"
                )
            for k, v in raw_map.items():
                if not isinstance(k, str) or not isinstance(v, str) or not k or not v:
                    raise ConfigError(
                        f"{sec.key('joint_map')}: got {format_value({k: v})}, expected an "
                        "MJCF joint name mapped to a URDF joint name"
                    )
            urdf = list(raw_map.values())
            twice = sorted({u for u in urdf if urdf.count(u) > 1})
            if twice:
                raise ConfigError(
                    f"{sec.key('joint_map')}: URDF joint {twice[0]!r} is mapped to more than "
                    "one MJCF joint"
                )
            pairs = tuple((str(k), str(v)) for k, v in raw_map.items())
        return cls(path, pairs, collisions)
