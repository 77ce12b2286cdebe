"""An arm on a whole robot (the chain from a base frame to the tip, everything else locked)
and a working posture (inside the limits, away from singularity, within effort)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fdi
from fdi.cli import robots as fdi_robots
from fdi.cli.catalog import arm_report
from fdi.core.schema import Section
from fdi.model.posture import working_posture
from fdi.model.robot_data import robot_data_dir
from fdi.model.spec import RobotSpec, chain_joints

from .conftest import assert_close

BAXTER = robot_data_dir() / "baxter_description/urdf/baxter.urdf"
TALOS = robot_data_dir() / "talos_data/robots/talos_full_v2.urdf"
LEFT = ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]


def test_the_chain_from_a_base_to_the_tip_is_the_arm():
    baxter = fdi.load_robot(BAXTER, ee_frame="left_gripper", base="left_arm_mount")
    assert list(baxter.model.names[1:]) == LEFT and baxter.nv == 7
    talos = fdi.load_robot(TALOS, ee_frame="gripper_left_base_link", base="torso_2_link")
    assert list(talos.model.names[1:]) == [f"arm_left_{i}_joint" for i in range(1, 8)]
    # the locked joints sit at their neutral value: the tip is where the whole robot puts it
    whole = fdi.load_robot(TALOS, ee_frame="gripper_left_base_link")
    q = whole.neutral()
    assert_close(talos.ee_position(talos.neutral()), whole.ee_position(q), rtol=0.0, atol=1e-12)


def test_a_chain_that_does_not_hold_is_refused():
    with pytest.raises(
        fdi.ModelError, match=r"^base: frame 'left_gripper' is not between the root"
    ):
        fdi.load_robot(BAXTER, ee_frame="left_arm_mount", base="left_gripper")
    with pytest.raises(
        fdi.ModelError, match=r"^base: no frame 'nope' in the model; body frames are: base, "
    ):
        fdi.load_robot(BAXTER, ee_frame="left_gripper", base="nope")
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(BAXTER))
    with pytest.raises(fdi.ModelError, match=r"^base: no joint moves 'left_arm_mount'"):
        chain_joints(model, "left_arm_mount", "left_arm_mount")


def test_robot_base_is_a_config_key(tmp_path):
    spec = RobotSpec.parse(
        Section(
            {"source": str(BAXTER), "ee_frame": "left_gripper", "base": "left_arm_mount"}, "robot"
        )
    )
    assert spec.base == "left_arm_mount" and list(spec.build().model.names[1:]) == LEFT


def test_the_working_posture_is_inside_the_limits_and_the_best_of_its_draws():
    robot = fdi.load_robot(BAXTER, ee_frame="left_gripper", base="left_arm_mount")
    p = working_posture(robot, samples=300, seed=3)
    again = working_posture(robot, samples=300, seed=3)
    assert np.array_equal(p.q, again.q)  # reproducible from its seed
    lo, hi = robot.limits
    span = hi - lo
    assert np.all(p.q >= lo + 0.1 * span - 1e-12) and np.all(p.q <= hi - 0.1 * span + 1e-12)
    assert p.sigma_min == pytest.approx(np.linalg.svd(robot.jacobian(p.q), compute_uv=False).min())
    effort = np.asarray(robot.model.effortLimit)
    assert np.all(np.abs(robot.gravity(p.q)) <= 0.5 * effort)
    assert_close(robot.integrate(robot.neutral(), p.angles), p.q, rtol=0.0, atol=1e-12)
    # more draws can only do better: the 300 are the first 300 of the 600
    assert working_posture(robot, samples=600, seed=3).sigma_min >= p.sigma_min
    assert p.sigma_min > 0.2  # [m]; the neutral posture has its elbow straight


def test_fdi_robots_shows_the_chain_and_a_posture(capsys):
    assert fdi_robots.main([str(BAXTER), "--tip", "left_gripper", "--base", "left_arm_mount"]) == 0
    out = capsys.readouterr().out
    assert (
        f"chain from left_arm_mount to left_gripper: 7 joints ({', '.join(LEFT)}); 12 others locked"
        in out
    )
    assert re.search(
        r"working posture \(initial\.q\).*: \[[-0-9., ]+\] rad, sigma_min 0\.\d+ m", out
    )
    rep = arm_report(BAXTER, tip="left_gripper", base="left_arm_mount")
    arm = fdi.load_robot(BAXTER, ee_frame="left_gripper", base="left_arm_mount")
    declared = 0.01 * np.asarray(arm.model.effortLimit)
    for k, f in enumerate(rep.force_equivalent):  # along x, y, z at the working posture
        assert f == arm.force_equivalent(rep.posture.q, declared, np.eye(3)[k])
        J_k = arm.jacobian(rep.posture.q)[k]
        assert np.max(np.abs(J_k * f) / declared) == pytest.approx(1.0, rel=1e-12)
    line = ", ".join(f"{a} {f:.3g} N" for a, f in zip("xyz", rep.force_equivalent, strict=True))
    assert f"force equivalent there of the declared Coulomb friction, along {line}" in out
    assert fdi_robots.main([str(BAXTER), "--base", "left_arm_mount"]) == 2
    assert (
        capsys.readouterr().err.strip()
        == "fdi-robots: error: --base: needs --tip, the frame the chain runs to"
    )
