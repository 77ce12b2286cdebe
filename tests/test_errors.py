"""Every bad model input gives its own FdiError with a message that names the problem."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.model.robot_data import ARMS

from .conftest import URDF


def test_missing_urdf(tmp_path):
    path = tmp_path / "nope.urdf"
    with pytest.raises(fdi.ModelError, match=re.escape(f"URDF file not found: '{path}'")):
        fdi.load_robot(path)


def test_malformed_urdf_passes_on_the_parsers_reason(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(
        '<robot name="x"><link name="a"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(
        fdi.ModelError,
        match=r"malformed URDF '.*bad\.urdf': Joint \[j\] is of type REVOLUTE but it does not "
        r"specify limits",
    ):
        fdi.load_robot(path)


def test_truncated_xml_passes_on_the_parsers_reason(tmp_path):
    path = tmp_path / "cut.urdf"
    path.write_text('<robot name="x"><link name="a">')
    with pytest.raises(fdi.ModelError, match=r"malformed URDF .*XML_ERROR_MISMATCHED_ELEMENT"):
        fdi.load_robot(path)


def test_unknown_frame_is_refused_before_pinocchio_can_crash():
    # getFrameId returns nframes for an unknown name and computeFrameJacobian then
    # segfaults: run in a subprocess so that a crash fails this test, not the session.
    code = textwrap.dedent(
        f"""
        import fdi
        try:
            fdi.load_robot({str(URDF)!r}, ee_frame="tool_tip", task="xy")
        except fdi.ModelError as exc:
            print(exc)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ee_frame: no frame 'tool_tip' in the model; frames are: ")
    for frame in ("universe", "base", "joint1", "link1", "joint2", "link2", "ee_joint", "ee"):
        assert frame in out.stdout


def test_task_larger_than_nv():
    with pytest.raises(
        fdi.ModelError,
        match=re.escape("task: 'xyz' has m=3 axes but the arm has only nv=2 joints"),
    ):
        fdi.load_robot(URDF, ee_frame="ee", task="xyz")


@pytest.mark.parametrize("task", ["", "zx", "xq", "xyzz"])
def test_malformed_task(task):
    with pytest.raises(fdi.ModelError, match=re.escape(f"task: got {task!r}, expected linear")):
        fdi.load_robot(URDF, task=task)


def test_orientation_axes_follow_the_linear_ones():
    from fdi.model.robot import parse_task

    assert parse_task("xyzrpy") == (0, 1, 2, 3, 4, 5)
    assert parse_task("xyy") == (0, 1, 5)  # x, y and the rotation about z: planar pose
    assert parse_task("rpy") == (3, 4, 5)
    assert fdi.load_robot("ur5", task="xyzrpy").m == 6


def test_unknown_robot_name_lists_the_valid_ones():
    valid = ", ".join(sorted(ARMS))
    with pytest.raises(
        fdi.ModelError,
        match=re.escape(f"unknown example-robot-data robot 'pandaa': expected one of {valid}"),
    ):
        fdi.load_robot("pandaa")


def test_unknown_locked_joint():
    with pytest.raises(
        fdi.ModelError, match=re.escape("locked_joints: no joint 'finger' in the model; joints")
    ):
        fdi.load_robot("panda", locked_joints=["finger"])


def test_bad_gravity_and_mass_scale():
    with pytest.raises(fdi.ModelError, match=re.escape("gravity: got [0, 1]")):
        fdi.load_robot(URDF, task="xy", gravity=[0, 1])
    robot = fdi.load_robot(URDF, task="xy")
    with pytest.raises(
        fdi.ModelError, match=re.escape("mass_scale: got -1.0, expected a finite number > 0")
    ):
        robot.with_mass_scale(-1.0)


def test_every_bad_input_is_caught_as_an_fdi_error(tmp_path):
    # what a caller catches: model, config, design and streaming errors, from real inputs
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("robot: [1, 2\n")
    cases = [
        lambda: fdi.load_robot("pandaa"),
        lambda: fdi.load_config(bad_yaml),
        lambda: fdi.design_gamma(fdi.load_robot(URDF, task="xy"), np.zeros(2), np.ones(2), -1.0),
    ]
    for case in cases:
        with pytest.raises(fdi.FdiError):
            case()


def test_robot_data_is_found_in_both_packaging_states(tmp_path, monkeypatch):
    from fdi.model import robot_data

    real = robot_data.robot_data_dir()
    assert (real / ARMS["panda"].urdf).is_file()
    # the loaders package's module names a folder from its build machine that may not exist:
    # an explicit FDI_ROBOT_DATA_DIR wins, and a wrong one falls through to site-packages
    monkeypatch.setenv("FDI_ROBOT_DATA_DIR", str(tmp_path / "missing"))
    assert robot_data.robot_data_dir() == real
    monkeypatch.setenv("FDI_ROBOT_DATA_DIR", str(real))
    assert robot_data.robot_data_dir() == real


def test_loaders_packaging_state_is_used_when_its_folder_exists(tmp_path, monkeypatch):
    import types

    from fdi.model import robot_data

    data = tmp_path / "robots"
    (data / "ur_description").mkdir(parents=True)
    pkg = types.ModuleType("example_robot_data")
    path_mod = types.ModuleType("example_robot_data.path")
    path_mod.EXAMPLE_ROBOT_DATA_MODEL_DIR = str(data)
    monkeypatch.setitem(sys.modules, "example_robot_data", pkg)
    monkeypatch.setitem(sys.modules, "example_robot_data.path", path_mod)
    monkeypatch.delenv("FDI_ROBOT_DATA_DIR", raising=False)
    assert robot_data.robot_data_dir() == data


def test_frame_name_shared_by_a_joint_and_a_body_picks_the_body():
    # Z1's URDF names a fixed joint and its child link both "gripperStator"
    robot = fdi.load_robot("z1", ee_frame="gripperStator")
    frame = robot.model.frames[robot.frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY


def _one_link(tmp_path, inertial: str) -> object:
    path = tmp_path / "arm.urdf"
    path.write_text(
        '<robot name="a"><link name="base"/>'
        f'<link name="tip">{inertial}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="tip"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>"
    )
    return path


@pytest.mark.parametrize(
    ("inertial", "message"),
    [
        (
            '<inertial><mass value="-1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
            'iyz="0"/></inertial>',
            "link 'tip' (joint 'j1'): mass -1.0, expected a finite mass >= 0",
        ),
        (
            '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="-1" ixy="0" ixz="0" '
            'iyz="0"/></inertial>',
            "link 'tip' (joint 'j1'): rotational inertia with eigenvalues [-1.0, 1.0, 1.0], "
            "expected positive semi-definite",
        ),
        (
            '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="5" ixy="0" ixz="0" '
            'iyz="0"/></inertial>',
            "link 'tip' (joint 'j1'): principal inertias [1.0, 1.0, 5.0] break a + b >= c",
        ),
        (
            '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
            'iyz="0"/></inertial>',
            "joint 'j1': the links it moves ('tip' and beyond) have no mass or inertia about its "
            "axis, so M is singular",
        ),
    ],
)
def test_an_arm_no_physical_body_could_be_is_refused_with_the_link_named(
    tmp_path, inertial, message
):
    with pytest.raises(fdi.ModelError, match=re.escape(message)):
        fdi.load_robot(_one_link(tmp_path, inertial), ee_frame="tip", task="x")
