"""fdi-robots and the URDF inspection behind it."""

from __future__ import annotations

import numpy as np
import pytest

import fdi
from fdi.cli import robots as fdi_robots
from fdi.cli.catalog import arm_report, list_arms

from .conftest import URDF


def test_list_names_every_table_arm(capsys):
    assert fdi_robots.main([]) == 0
    out = capsys.readouterr().out
    for name in list_arms():
        assert name in out


def test_report_of_the_papers_arm():
    rep = arm_report(URDF)
    assert (rep.nq, rep.nv) == (2, 2)
    assert [j.name for j in rep.joints] == ["joint1", "joint2"]
    assert rep.joints[0].damping == pytest.approx(2.288)
    assert rep.joints[1].lower == pytest.approx(-3.14159265)
    assert rep.suggested_ee_frame == "ee" and "link2" in rep.body_frames
    assert rep.problems == ()


def test_report_of_panda_locks_the_fingers_and_kinova_has_continuous_joints():
    panda = arm_report("panda")
    assert (panda.nq, panda.nv) == (7, 7) and panda.suggested_ee_frame == "panda_hand_tcp"
    assert len(panda.joints) == 9  # the URDF still has the fingers
    kinova = arm_report("kinova")
    assert (kinova.nq, kinova.nv) == (9, 6)
    assert sum(j.type == "continuous" for j in kinova.joints) == 3


def test_report_finds_the_problems_a_dynamics_user_needs_to_know(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(
        '<robot name="b"><link name="a"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="5" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="c"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>'
        '<limit lower="1" upper="-1" effort="0" velocity="1"/></joint></robot>'
    )
    rep = arm_report(path)
    assert "joint 'j': lower limit 1.0 >= upper -1.0" in rep.problems
    assert "joint 'j': effort limit 0.0, expected > 0" in rep.problems
    assert any(p.startswith("link 'a': principal inertias") for p in rep.problems)


def test_unknown_arm_exits_2_with_one_line(capsys):
    assert fdi_robots.main(["pandaa"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fdi-robots: error: unknown example-robot-data robot 'pandaa'")
    assert len(err.strip().splitlines()) == 1


def test_show_prints_limits_and_frames(capsys):
    assert fdi_robots.main(["ur5"]) == 0
    out = capsys.readouterr().out
    assert "nq = 6, nv = 6" in out and "shoulder_pan_joint" in out and "tool0" in out
    assert fdi.load_robot("ur5").ee_frame == "tool0"


def _reversed_urdf(tmp_path):
    """The paper's arm with its two joints written in the opposite order in the file."""
    text = URDF.read_text()
    j1 = text[text.index('  <joint name="joint1"') : text.index("</joint>") + len("</joint>")]
    start2 = text.index('  <joint name="joint2"')
    j2 = text[start2 : text.index("</joint>", start2) + len("</joint>")]
    path = tmp_path / "reversed.urdf"
    path.write_text(text.replace(j2, "@J2@").replace(j1, j2).replace("@J2@", j1))
    return path


def test_joints_are_shown_in_joint_vector_order_with_the_urdf_order(tmp_path, capsys):
    # per-joint config values follow the joint vector: a table in file order would put
    # them backwards on an arm whose URDF lists its joints tip first (SO-101's does)
    path = _reversed_urdf(tmp_path)
    rep = arm_report(path)
    assert [(j.name, j.index, j.urdf_index) for j in rep.joints] == [
        ("joint1", 0, 1),
        ("joint2", 1, 0),
    ]
    assert [fdi.load_robot(path, task="xy").model.names[i] for i in (1, 2)] == ["joint1", "joint2"]
    assert fdi_robots.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "the URDF lists them in another order (its column 'urdf #')" in out
    rows = [
        line.split() for line in out.splitlines() if line.split()[1:2] in (["joint1"], ["joint2"])
    ]
    assert [(r[0], r[1], r[-1]) for r in rows] == [("0", "joint1", "1"), ("1", "joint2", "0")]


def test_the_stiff_joint_check_matches_the_plants(capsys):
    # Kinova's wrist with 1 % Coulomb friction: the substeps fdi-sim's plant.substeps: auto
    # would take at the neutral posture
    from fdi.world.plant import plant_stiffness
    from fdi.world.plant_config import PlantConfig

    rep = arm_report("kinova")
    robot = fdi.load_robot("kinova", task="x")
    fc = 0.01 * robot.model.effortLimit
    z = np.zeros(robot.nv)
    cfg = PlantConfig(fc, fc, 0.01, 1.0, np.zeros(1), z, 0)
    assert rep.stiffness == plant_stiffness(robot, cfg, robot.neutral(), 1.0e-3)
    assert rep.stiffness.substeps > 10 and rep.stiffness.joint.endswith("joint_6")
    assert fdi_robots.main(["kinova"]) == 0
    assert f"{rep.stiffness.substeps} RK4 substeps per 1 ms period" in capsys.readouterr().out


def test_every_robot_of_example_robot_data_is_an_arm_by_name_or_refused_with_a_reason():
    # "every": checked against the URDFs installed, so a new example-robot-data release
    # with a robot neither table names fails here
    from fdi.model.robot_data import ARMS, REFUSED, robot_data_dir

    root = robot_data_dir()
    installed = {str(p.relative_to(root)) for p in root.rglob("*.urdf")}
    named = {e.urdf for e in ARMS.values()} | {u for r in REFUSED.values() for u in r.urdfs}
    assert installed == named
    assert not set(ARMS) & set(REFUSED)


@pytest.mark.parametrize("name", sorted(list_arms()))
def test_every_arm_by_name_loads_with_its_chain(name):
    entry = list_arms()[name]
    robot = fdi.load_robot(name, task="xyz" if name not in TWO_JOINTS else "xy")
    assert robot.ee_frame == entry.ee_frame and robot.nv >= 2
    assert not set(entry.locked_joints) & set(robot.model.names)
    if entry.base:  # a whole robot: only the chain from base to tip moves
        assert robot.nv == 7  # the seven arm joints of Baxter, TIAGo and PR2


def test_a_refused_robot_says_why():
    with pytest.raises(fdi.ModelError) as e:
        fdi.load_robot("anymal")
    assert str(e.value) == (
        "example-robot-data robot 'anymal' is not loaded by name: a legged robot with no "
        "arm: nothing for a wrist force/torque sensor to diagnose"
    )
    assert fdi_robots.main(["so100"]) == 2


TWO_JOINTS = {
    "double_pendulum",
    "double_pendulum_continuous",
    "double_pendulum_simple",
    "asr_twodof",
}
