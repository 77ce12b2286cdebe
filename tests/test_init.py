"""fdi-init: the generated config loads as it is, says how each value was chosen, and runs
the experiment on the first try on an arm that meets its acceptance (benchmarks/init_table.py
measures the others)."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

import fdi
from fdi.cli.init import main as init_main
from fdi.config.experiment import load_config
from fdi.config.generate import generate
from fdi.control.null_space import design_null_space
from fdi.core.errors import DesignError

from .conftest import ROOT


def test_the_generated_config_runs_on_the_first_try(tmp_path, capsys):
    out = tmp_path / "ur5.yaml"
    assert init_main(["ur5", "--tip", "tool0", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: ur5, n = 6, task xyz, fault [")
    text = out.read_text()
    for said in (
        "1 % of each joint's effort limit",
        "fdi.observers.gains.design_lambda at the posture",
        "10 force equivalents of the declared uncertainty",
        "is the stiffest",
    ):
        assert said in text, said
    cfg = load_config(out, ["simulation.horizon=3.0", "fault.onset=1.0"])
    res = {s: fdi.simulate(cfg, s) for s in fdi.SCENARIOS}
    f, a = res["fault"].summary, res["accommodated"].summary
    assert f.detection_delay is not None and f.detection_delay <= 0.010  # [s]
    assert sum(r.summary.false_alarms for r in res.values()) == 0
    assert f.impedance_error_rms_after_fault >= 2.0 * a.impedance_error_rms_after_fault
    assert all(r.summary.joint_limit_violations == 0 for r in res.values())


def test_a_planar_arm_gets_the_axes_of_its_plane(tmp_path):
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from init_table import PLANAR3

    urdf = tmp_path / "planar3.urdf"
    urdf.write_text(PLANAR3)
    r = generate(str(urdf), "tip")
    assert r.robot.task == "xz" and r.robot.nv == 3 and r.sigma_min > 0.1
    assert f"source: {urdf.resolve()}" in r.text


def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys):
    assert init_main(["ur5", "--tip", "nope", "--out", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert re.match(r"fdi-init: error: ee_frame: no frame 'nope' in the model", err)
    assert "\n" not in err and not (tmp_path / "x.yaml").exists()
    # an arm whose URDF gives no effort limits: every share fdi-init takes is of them
    assert init_main(["double_pendulum", "--tip", "link2", "--out", str(tmp_path / "p.yaml")]) == 2
    assert capsys.readouterr().err.strip() == (
        "fdi-init: error: joints joint1, joint2 of the chain have no effort limit in the URDF "
        "(<limit effort=...> missing or 0): the declared friction, the posture's gravity check "
        "and the fault's size are shares of it; give the URDF its effort limits"
    )
    assert init_main(["ur5"]) == 2  # --tip is required
    assert capsys.readouterr().err.strip() == (
        "fdi-init: error: the following arguments are required: --tip"
    )


def test_null_space_gains_beat_the_declared_friction(tmp_path):
    # SO-101 (n = 4, m = 3): with the shipped arms' 25 1/s^2 the friction held its elbow
    # 0.7 rad off the posture after the fault's transient, past a limit; the designed gains
    # keep every joint inside on the same run
    r = generate("so101", "gripper_frame_link")
    g = r.null_space
    assert g is not None and g.stiffness == 2500.0 and g.damping == 100.0  # at the cap
    # the fault is at least twice the bias measured to be detectable along it (0.01 N: the
    # rounding of the written fault)
    assert 0 < r.minimum_detectable and np.linalg.norm(r.fault) >= 2 * r.minimum_detectable - 0.01
    assert np.isclose(
        g.deviation * g.stiffness * g.mass, np.linalg.norm(0.01 * r.robot.effort_limits)
    )
    out = tmp_path / "so101.yaml"
    out.write_text(r.text)
    short = ["simulation.horizon=2.5", "fault.onset=1.0"]
    weak = ["controller.null_space.stiffness=25.0", "controller.null_space.damping=10.0"]
    designed = fdi.simulate(load_config(out, short), "accommodated").summary
    shipped = fdi.simulate(load_config(out, short + weak), "accommodated").summary
    assert designed.joint_limit_violations == 0
    assert shipped.joint_limit_violations > 100


def test_design_null_space_identity_and_errors():
    robot = fdi.load_robot("panda", task="xyz")
    q = robot.neutral()
    q[3], q[5] = -1.5, 1.5
    tau = np.full(robot.nv, 0.1)  # [N m]
    g = design_null_space(robot, q, tau, deviation=1.0)  # well inside the clip
    # lightest self-motion inertia, against brute force over random null vectors (seed 1)
    T = robot.terms(q, np.zeros(robot.nv))
    N = np.linalg.svd(T.J)[2][3:].T
    u = N @ np.random.default_rng(1).normal(size=(4, 20000))
    u /= np.linalg.norm(u, axis=0)
    brute = np.min(np.einsum("ik,ij,jk->k", u, T.M, u))
    assert g.mass <= brute <= g.mass * 1.05
    assert np.isclose(g.stiffness, np.linalg.norm(tau) / (g.mass * 1.0), rtol=1e-12)
    assert np.isclose(g.damping, 2.0 * np.sqrt(g.stiffness), rtol=1e-12)
    with pytest.raises(DesignError) as e:
        design_null_space(robot, q, tau[:3])
    assert str(e.value) == (
        "torque_bound: got [0.1, 0.1, 0.1], expected 7 finite numbers >= 0 [N m]"
    )
    with pytest.raises(DesignError) as e:
        design_null_space(robot, q, tau, deviation=0.0)
    assert str(e.value) == "deviation: got 0.0, expected a number > 0"
    with pytest.raises(DesignError) as e:
        design_null_space(fdi.load_robot("ur5", task="xyzrpy"), np.zeros(6), np.ones(6))
    assert str(e.value) == "no null space: the arm has nv=6 joints for m=6 task axes"


@pytest.mark.parametrize(
    ("case", "message"),
    [
        (
            "tip is the root",
            "--tip: no joint moves 'base' (it is fixed to the root); give a "
            "frame at the end of the arm (fdi-robots lists the body frames)",
        ),
        (
            "tip is the base",
            "--tip: 'link1' is --base too; the arm runs from --base to a frame it moves",
        ),
        (
            "two parents",
            "URDF '{urdf}': link 'ee' is the child of 2 joints (ee_joint, dup); a "
            "kinematic tree gives each link one parent",
        ),
        (
            "a dangling joint",
            # urdfdom's own words, passed on
            "malformed URDF '{urdf}': Failed to build tree: child link [nowhere] of joint "
            "[dup] not found",
        ),
        ("too large", "URDF '{urdf}': 20971521 bytes, expected a URDF of at most 20971520"),
        ("a fifo", "URDF '{urdf}' is not a regular file (a device or a FIFO)"),
    ],
)
def test_an_arm_fdi_init_cannot_take_is_one_line(case, message, tmp_path, capsys):
    from .conftest import URDF

    urdf, tip, extra = tmp_path / "arm.urdf", "ee", []
    text = URDF.read_text()
    dup = '<joint name="dup" type="fixed"><parent link="base"/><child link="{0}"/></joint>'
    if case == "tip is the root":
        tip = "base"
    elif case == "tip is the base":
        tip, extra = "link1", ["--base", "link1"]
    elif case == "two parents":
        text = text.replace("</robot>", dup.format("ee") + "</robot>")
    elif case == "a dangling joint":
        text = text.replace("</robot>", dup.format("nowhere") + "</robot>")
    if case == "too large":
        with open(urdf, "wb") as f:  # sparse: the size is refused before anything is read
            f.truncate(20 * 2**20 + 1)
    elif case == "a fifo":
        os.mkfifo(urdf)
    else:
        urdf.write_text(text)
    out = tmp_path / "x.yaml"
    assert init_main([str(urdf), "--tip", tip, *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "fdi-init: error: " + message.format(urdf=urdf) and not out.exists()
