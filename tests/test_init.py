"""fdi-init: the generated config loads as it is, says how each value was chosen, and runs
the experiment on the first try on an arm that meets its acceptance (benchmarks/init_table.py
measures the others)."""

from __future__ import annotations

import re

import fdi
from fdi.config import load_config
from fdi.init_cli import main as init_main
from fdi.init_config import generate

from .conftest import ROOT


def test_the_generated_config_runs_on_the_first_try(tmp_path, capsys):
    out = tmp_path / "ur5.yaml"
    assert init_main(["ur5", "--tip", "tool0", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: ur5, n = 6, task xyz, fault [")
    text = out.read_text()
    for said in (
        "1 % of each joint's effort limit",
        "fdi.gains.design_lambda at the posture",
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
    assert init_main(["ur5"]) == 2  # --tip is required
    assert capsys.readouterr().err.strip() == (
        "fdi-init: error: the following arguments are required: --tip"
    )
