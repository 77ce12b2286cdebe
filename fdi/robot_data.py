"""Where the arms of example-robot-data live, whichever way the package was installed.

Two packaging states exist (see docs/model.md):

- ``example-robot-data`` >= 6 ships only the robot files, under
  ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``, with no Python module;
- ``example-robot-data-loaders`` (which pins example-robot-data 5) adds the module
  ``example_robot_data`` whose ``path.EXAMPLE_ROBOT_DATA_MODEL_DIR`` names the folder, but
  that path is the one of the machine that built the wheel and may not exist here.

So the folder is searched for, in this order: the ``FDI_ROBOT_DATA_DIR`` environment
variable, the loaders module's path when it exists, then every ``site-packages`` folder on
``sys.path``. The table below is data, not code: one row per arm, no per-arm logic.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import ModelError

__all__ = ["ARMS", "ArmEntry", "arm_entry", "robot_data_dir"]

_SHARE = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


@dataclass(frozen=True)
class ArmEntry:
    """A fixed-base arm of example-robot-data.

    urdf: path of the URDF relative to the robots folder
    ee_frame: suggested end-effector frame
    locked_joints: joints locked by default (grippers), at their neutral value
    """

    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...] = ()


ARMS: dict[str, ArmEntry] = {
    "panda": ArmEntry(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur3": ArmEntry("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ArmEntry("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ArmEntry("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "kinova": ArmEntry("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ArmEntry("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "z1": ArmEntry("z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",)),
    "so101": ArmEntry("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "double_pendulum": ArmEntry("double_pendulum_description/urdf/double_pendulum.urdf", "link2"),
}


def _candidates() -> list[Path]:
    found: list[Path] = []
    env = os.environ.get("FDI_ROBOT_DATA_DIR")
    if env:
        found.append(Path(env))
    try:  # the loaders packaging state
        from example_robot_data.path import (  # type: ignore[import-not-found]
            EXAMPLE_ROBOT_DATA_MODEL_DIR,
        )

        found.append(Path(EXAMPLE_ROBOT_DATA_MODEL_DIR))
    except ImportError:
        pass
    for entry in sys.path:
        if entry and Path(entry).name in ("site-packages", "dist-packages"):
            found.append(Path(entry) / _SHARE)
    found.append(Path(sys.prefix) / "share" / "example-robot-data" / "robots")
    return found


def robot_data_dir() -> Path:
    """The folder that holds example-robot-data's ``*_description`` folders."""
    tried = _candidates()
    for path in tried:
        if (path / "ur_description").is_dir() or (path / "panda_description").is_dir():
            return path
    raise ModelError(
        "example-robot-data is not installed: no robots folder among "
        + ", ".join(str(p) for p in tried)
        + " (pip install example-robot-data, or set FDI_ROBOT_DATA_DIR)"
    )


def arm_entry(name: str) -> ArmEntry:
    """The table row of an example-robot-data arm, or a ModelError listing the valid names."""
    try:
        return ARMS[name]
    except KeyError:
        raise ModelError(
            f"unknown example-robot-data robot {name!r}: expected one of " + ", ".join(sorted(ARMS))
        ) from None
