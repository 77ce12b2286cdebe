"""The warnings a run gives by itself (fdi.sim.checks): each fires on the case it names
and stays silent on the shipped experiment."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import fdi
from fdi.cli import sim as cli
from fdi.config.experiment import load_config
from fdi.sim.checks import run_warnings

from .conftest import CONFIGS, assert_close

REAL = CONFIGS / "reyes_kelly.yaml"
SHORT = ["simulation.horizon=1.5", "fault.onset=0.5"]


@pytest.fixture(scope="module")
def shipped():
    cfg = load_config(REAL, SHORT)
    robot = cfg.robot.build()
    return cfg, robot, {s: fdi.simulate(cfg, s) for s in fdi.SCENARIOS}


def test_the_shipped_experiment_has_no_warning(shipped):
    cfg, robot, results = shipped
    assert run_warnings(cfg, robot, results) == []


def test_worse_accommodation_and_joint_limits_are_said(shipped):
    cfg, robot, results = shipped
    e = results["fault"].summary.impedance_error_rms_after_fault
    worse = dataclasses.replace(
        results["accommodated"].summary, impedance_error_rms_after_fault=2 * e
    )
    out_of_limits = dataclasses.replace(results["healthy"].summary, joint_limit_violations=7)
    changed = {
        **results,
        "accommodated": dataclasses.replace(results["accommodated"], summary=worse),
        "healthy": dataclasses.replace(results["healthy"], summary=out_of_limits),
    }
    lines = run_warnings(cfg, robot, changed)
    assert lines[0].startswith("accommodation made the impedance error worse than none: ")
    assert "(0.50x)" in lines[0]
    assert lines[1] == (
        "healthy: a joint reached its position limit in 7 samples, on its stops "
        "(joint_limit_violations; the observer holds its estimate there, docs/model.md)"
    )


def test_an_estimate_at_the_fault_sets_bound_is_said():
    cfg = load_config(REAL, [*SHORT, "observer.projection={kind: box, lower: -5.0, upper: 5.0}"])
    robot = cfg.robot.build()
    r = fdi.simulate(cfg, "fault")
    assert_close(r.summary.fault_estimate_final, [5.0, 5.0], rtol=0.0, atol=1e-9)
    lines = run_warnings(cfg, robot, {"fault": r})
    assert lines == [
        "fault: the estimate ends at the fault set's bound on x, y (observer.projection [-5, 5] "
        "N): the fault may be larger than the set, or the estimate ran off"
    ]


def test_the_force_equivalent_is_the_torque_bound_through_the_jacobian(shipped):
    cfg, robot, _ = shipped
    q0, tau_bar = cfg.simulation.q0, cfg.observer.uncertainty.torque_bound
    J = robot.jacobian(q0)
    for u in (np.array([1.0, 0.0]), np.array([0.6, 0.8])):
        f = robot.force_equivalent(q0, tau_bar, u)
        t = J.T @ (f * u)
        assert np.max(np.abs(t) / tau_bar) == pytest.approx(1.0, rel=1e-12)  # on the bound


def test_a_fault_within_the_force_equivalent_is_said(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["--robot", str(REAL), "--out", str(out), "--no-plots", "--log", "none"]
    sets = [f"--set={s}" for s in SHORT] + ["--set=fault.value=[0.3, 0.2]"]
    assert cli.main([*args, *sets]) == 0
    err = capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    (line,) = [w for w in summary["warnings"] if w.startswith("the fault (0.361 N)")]
    assert f"fdi-sim: warning: {line}" in err.splitlines()
    # so small a bias is not detected either, and the run says that too, for both runs
    assert summary["warnings"][:2] == [
        f"{s}: the fault was never detected in the 1 s after its onset at 0.5 s: it is "
        "smaller than what the threshold can see at this posture under the declared "
        "uncertainty (fdi.minimum_detectable_bias measures that size along any direction)"
        for s in ("fault", "accommodated")
    ]
