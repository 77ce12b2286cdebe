"""Where the arms of example-robot-data live, whichever way the package was installed.

Two packaging states exist (see docs/model.md):

- ``example-robot-data`` >= 6 ships only the robot files, under
  ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``, with no Python module;
- ``example-robot-data-loaders`` (which pins example-robot-data 5) adds the module
  ``example_robot_data`` whose ``path.EXAMPLE_ROBOT_DATA_MODEL_DIR`` names the folder, but
  that path is the one of the machine that built the wheel and may not exist here.

So the folder is searched for, in this order: the ``FDI_ROBOT_DATA_DIR`` environment
variable, the loaders module's path when it exists, then every ``site-packages`` folder on
``sys.path``. The tables below are data, not code: one row per arm, no per-arm logic, and
one per robot that is not loaded by name, with the reason.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ModelError

__all__ = ["ARMS", "REFUSED", "ArmEntry", "Refusal", "arm_entry", "robot_data_dir"]

_SHARE = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


@dataclass(frozen=True)
class ArmEntry:
    """A serial arm of example-robot-data, loadable by name.

    urdf: path of the URDF relative to the robots folder
    ee_frame: suggested end-effector frame
    locked_joints: joints locked by default (grippers), at their neutral value
    base: on a whole robot, the frame the arm's chain starts from (``load_robot``'s
        ``base``): every joint off the chain from it to ee_frame is locked
    """

    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...] = ()
    base: str | None = None


@dataclass(frozen=True)
class Refusal:
    """A robot of example-robot-data that fdi does not load by name, and why.

    urdfs: its URDFs relative to the robots folder; reason: one line for the user."""

    urdfs: tuple[str, ...]
    reason: str


_UR = "ur_description/urdf/"
_TIAGO = "tiago_description/robots/"

# every fixed-base serial arm, and the arms of robots standing on a fixed or wheeled base
ARMS: dict[str, ArmEntry] = {
    "panda": ArmEntry(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "panda_collision": ArmEntry(
        "panda_description/urdf/panda_collision.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur3": ArmEntry(_UR + "ur3_robot.urdf", "tool0"),
    "ur3_limited": ArmEntry(_UR + "ur3_joint_limited_robot.urdf", "tool0"),
    "ur3_gripper": ArmEntry(_UR + "ur3_gripper.urdf", "tool0"),
    "ur5": ArmEntry(_UR + "ur5_robot.urdf", "tool0"),
    "ur5_limited": ArmEntry(_UR + "ur5_joint_limited_robot.urdf", "tool0"),
    "ur5_gripper": ArmEntry(_UR + "ur5_gripper.urdf", "tool0"),
    "ur10": ArmEntry(_UR + "ur10_robot.urdf", "tool0"),
    "ur10_limited": ArmEntry(_UR + "ur10_joint_limited_robot.urdf", "tool0"),
    "kinova": ArmEntry("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ArmEntry("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "z1": ArmEntry("z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",)),
    "so101": ArmEntry("so_arm_description/urdf/so101.urdf", "gripper_frame_link", ("gripper",)),
    "talos_arm": ArmEntry(
        "talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link", ("gripper_left_joint",)
    ),
    "finger_edu": ArmEntry("finger_edu_description/robots/finger_edu.urdf", "finger_tip_link"),
    "double_pendulum": ArmEntry("double_pendulum_description/urdf/double_pendulum.urdf", "link2"),
    "double_pendulum_continuous": ArmEntry(
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf", "link2"
    ),
    "double_pendulum_simple": ArmEntry(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf", "link2"
    ),
    "asr_twodof": ArmEntry("asr_twodof_description/urdf/TwoDofs.urdf", "Tip"),
    "baxter_left": ArmEntry(
        "baxter_description/urdf/baxter.urdf", "left_gripper", base="left_arm_mount"
    ),
    "baxter_right": ArmEntry(
        "baxter_description/urdf/baxter.urdf", "right_gripper", base="right_arm_mount"
    ),
    "tiago": ArmEntry(_TIAGO + "tiago.urdf", "arm_tool_link", base="torso_lift_link"),
    "tiago_no_hand": ArmEntry(
        _TIAGO + "tiago_no_hand.urdf", "arm_tool_link", base="torso_lift_link"
    ),
    "tiago_dual_left": ArmEntry(
        _TIAGO + "tiago_dual.urdf", "arm_left_tool_link", base="torso_lift_link"
    ),
    "tiago_dual_right": ArmEntry(
        _TIAGO + "tiago_dual.urdf", "arm_right_tool_link", base="torso_lift_link"
    ),
    "tiago_pro_left": ArmEntry(
        "tiago_pro_description/robots/tiago_pro.urdf", "arm_left_tool_link", base="torso_lift_link"
    ),
    "tiago_pro_right": ArmEntry(
        "tiago_pro_description/robots/tiago_pro.urdf",
        "arm_right_tool_link",
        base="torso_lift_link",
    ),
    "pr2_left": ArmEntry(
        "pr2_description/urdf/pr2.urdf", "l_gripper_tool_frame", base="torso_lift_link"
    ),
    "pr2_right": ArmEntry(
        "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame", base="torso_lift_link"
    ),
}

_LEGS = "a legged robot with no arm: nothing for a wrist force/torque sensor to diagnose"
_FLOATING = (
    "its arm rides a base that moves (legs or rotors), and fdi's plant has a fixed base: "
    "the body's motion would be missing from M, C and g"
)
_HAND = (
    "a hand: four short fingers branching from a palm, no wrist sensor at a tip, and "
    "inertias that break the triangle inequality"
)
_HUMANOID = (
    "a humanoid: its arms ride a torso carried by legs, and fdi's plant has a fixed base; "
    "a humanoid's arm standing still can be studied from the URDF with --base and --tip "
    "(docs/arms.md), or TALOS's by name as talos_arm"
)

# every other robot of example-robot-data, with the reason (tests/test_catalog.py checks
# that the two tables cover every URDF installed)
REFUSED: dict[str, Refusal] = {
    "a1": Refusal(("a1_description/urdf/a1.urdf",), _LEGS),
    "anymal": Refusal(("anymal_b_simple_description/robots/anymal.urdf",), _LEGS),
    "anymal_c": Refusal(("anymal_c_simple_description/urdf/anymal.urdf",), _LEGS),
    "b1": Refusal(("b1_description/urdf/b1.urdf",), _LEGS),
    "bolt": Refusal(("bolt_description/robots/bolt.urdf",), _LEGS),
    "go1": Refusal(("go1_description/urdf/go1.urdf",), _LEGS),
    "go2": Refusal(("go2_description/urdf/go2.urdf",), _LEGS),
    "hyq": Refusal(("hyq_description/robots/hyq_no_sensors.urdf",), _LEGS),
    "laikago": Refusal(("laikago_description/urdf/laikago.urdf",), _LEGS),
    "quadruped": Refusal(("quadruped_description/urdf/quadruped.urdf",), _LEGS),
    "solo": Refusal(("solo_description/robots/solo.urdf",), _LEGS),
    "solo12": Refusal(("solo_description/robots/solo12.urdf",), _LEGS),
    "alexander": Refusal(
        ("alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",),
        "the lower body of a humanoid: legs, no arm",
    ),
    "anymal_kinova": Refusal(
        ("anymal_b_simple_description/robots/anymal-kinova.urdf",),
        _FLOATING + "; the arm alone is kinova",
    ),
    "b1_z1": Refusal(("b1_description/urdf/b1-z1.urdf",), _FLOATING + "; the arm alone is z1"),
    "borinot": Refusal(("borinot_description/urdf/borinot_flying_arm_2.urdf",), _FLOATING),
    "hextilt": Refusal(("hextilt_description/urdf/hextilt_flying_arm_5.urdf",), _FLOATING),
    "hector": Refusal(
        ("hector_description/robots/quadrotor_base.urdf",), "a quadrotor: no joints, no arm"
    ),
    "iris": Refusal(
        ("iris_description/robots/iris.urdf", "iris_description/robots/iris_simple.urdf"),
        "a quadrotor: its only joints are rotors (no effort limit), no arm",
    ),
    "allegro_left": Refusal(("allegro_hand_description/urdf/allegro_left_hand.urdf",), _HAND),
    "allegro_right": Refusal(("allegro_hand_description/urdf/allegro_right_hand.urdf",), _HAND),
    "talos": Refusal(
        (
            "talos_data/robots/talos_full_v2.urdf",
            "talos_data/robots/talos_full_v2_box.urdf",
            "talos_data/robots/talos_reduced.urdf",
            "talos_data/robots/talos_reduced_box.urdf",
            "talos_data/robots/talos_reduced_corrected.urdf",
        ),
        _HUMANOID,
    ),
    "romeo": Refusal(
        (
            "romeo_description/urdf/romeo.urdf",
            "romeo_description/urdf/romeo_small.urdf",
            "romeo_description/urdf/romeo_laas_small.urdf",
        ),
        _HUMANOID,
    ),
    "icub": Refusal(
        ("icub_description/robots/icub.urdf", "icub_description/robots/icub_reduced.urdf"),
        _HUMANOID,
    ),
    "g1": Refusal(
        (
            "g1_description/urdf/g1_29dof_rev_1_0.urdf",
            "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
        ),
        _HUMANOID,
    ),
    "alex": Refusal(
        (
            "alex_description/urdf/alex_nub_hands.urdf",
            "alex_description/urdf/alex_psyonic_hands.urdf",
            "alex_description/urdf/alex_sake_hands.urdf",
        ),
        _HUMANOID,
    ),
    "simple_humanoid": Refusal(
        (
            "simple_humanoid_description/urdf/simple_humanoid.urdf",
            "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
        ),
        _HUMANOID,
    ),
    "human": Refusal(("human_description/robots/human.urdf",), _HUMANOID),
    "centauro": Refusal(
        ("centauro_description/urdf/centauro.urdf",),
        _FLOATING + "; its wheels are revolute joints without position limits",
    ),
    "so100": Refusal(
        ("so_arm_description/urdf/so100.urdf",),
        "its gripper joint and the link it moves from are both named 'gripper', and "
        "Pinocchio cannot lock that joint (several frames match the name); so101 is its "
        "successor",
    ),
    "ur3_malformed": Refusal(
        (_UR + "ur3.urdf",),
        "ur_description/urdf/ur3.urdf is malformed (Pinocchio refuses it); ur3 by name loads "
        "ur3_robot.urdf",
    ),
}


def _candidates() -> list[Path]:
    found: list[Path] = []
    env = os.environ.get("FDI_ROBOT_DATA_DIR")
    if env:
        found.append(Path(env))
    try:  # the loaders packaging state
        from example_robot_data.path import (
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
        if name in REFUSED:
            raise ModelError(
                f"example-robot-data robot {name!r} is not loaded by name: {REFUSED[name].reason}"
            ) from None
        raise ModelError(
            f"unknown example-robot-data robot {name!r}: expected one of " + ", ".join(sorted(ARMS))
        ) from None
