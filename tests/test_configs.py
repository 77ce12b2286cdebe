"""Every shipped config: it loads, a short run stays finite, and in the ideal variant the
estimate converges. Short horizons keep this fast (about 1 s per config)."""

from __future__ import annotations

import numpy as np
import pytest

import fdi

from .conftest import CONFIGS, ROOT, assert_close

ALL = sorted(CONFIGS.glob("*.yaml"))
ARMS = [p for p in ALL if not p.stem.startswith("reyes_kelly")]


# each shipped config: its arm (nq, nv, m) and the fault it injects, as docs/arms.md states
SHIPPED = {
    "reyes_kelly": ((2, 2, 2), [10.0, 8.0]),
    "reyes_kelly_ideal": ((2, 2, 2), [10.0, 8.0]),
    "panda": ((7, 7, 3), [20.0, 16.0, -12.0]),
    "ur5": ((6, 6, 3), [10.0, 8.0, -6.0]),
    "kinova": ((9, 6, 3), [8.0, 6.0, -5.0]),
    "z1": ((6, 6, 3), [16.0, 12.0, -10.0]),
}


def test_each_shipped_config_builds_the_arm_and_fault_it_states():
    assert {p.stem for p in ALL} == set(SHIPPED)
    for path in ALL:
        cfg = fdi.load_config(path)
        robot = cfg.robot.build()
        sizes, fault = SHIPPED[path.stem]
        assert (robot.nq, robot.nv, robot.m) == sizes, path.stem
        assert cfg.fault.kind == "bias" and cfg.fault.value.tolist() == fault, path.stem
        text = (ROOT / "README.md").read_text()
        assert f"configs/{path.name}" in text or f"`{path.name}`" in text, path.name


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_short_run_is_finite(path):
    cfg = fdi.load_config(path, ["simulation.horizon=0.3", "fault.onset=0.1"])
    r = fdi.simulate(cfg, "accommodated")
    assert r.completed and len(r.series["t"]) == 301
    for key in ("q", "v", "tau", "w", "residual", "threshold", "xi_true"):
        assert np.all(np.isfinite(r.series[key])), key


@pytest.mark.parametrize("path", ARMS, ids=lambda p: p.stem)
def test_estimate_converges_in_the_ideal_variant(path):
    cfg = fdi.load_config(path, ["simulation.horizon=1.2", "fault.onset=0.2"])
    s = fdi.simulate(cfg, "accommodated", ideal=True).summary
    assert s.detected and s.detection_delay <= 0.020
    assert s.false_alarms == 0
    assert len(s.isolated_axes) == cfg.m
    # within 2 % of the true bias one second after the onset
    assert_close(s.fault_estimate_final, cfg.fault.value, rtol=0.02, atol=0.0)


@pytest.mark.parametrize("path", ARMS, ids=lambda p: p.stem)
def test_posture_is_away_from_singularities_and_limits(path):
    cfg = fdi.load_config(path)
    robot = cfg.robot.build()
    T = robot.terms(cfg.simulation.q0, np.zeros(robot.nv))
    assert np.linalg.svd(T.J, compute_uv=False).min() > 5 * cfg.controller.sigma_min
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for j in robot.model.joints[1:]:
        if j.nq == 1 and hi[j.idx_q] > lo[j.idx_q]:
            assert lo[j.idx_q] + 0.1 < cfg.simulation.q0[j.idx_q] < hi[j.idx_q] - 0.1


def test_two_joints_cannot_serve_a_three_axis_task(tmp_path):
    # n < m is refused when the config is read, before anything runs
    text = (CONFIGS / "reyes_kelly.yaml").read_text().replace("task: xy ", "task: xyz")
    text = text.replace("../robots/", str(CONFIGS.parent / "robots") + "/")
    path = tmp_path / "rk3d.yaml"
    path.write_text(text)
    with pytest.raises(
        fdi.ConfigError, match=r"robot: task: 'xyz' has m=3 axes but the arm has only nv=2"
    ):
        fdi.load_config(path)


@pytest.mark.parametrize("name", ["panda", "ur5", "z1"])
def test_redundant_arms_stay_inside_joint_limits_for_10_s(name):
    # n > m: the null-space posture term keeps the elbow where it was, under the push
    cfg = fdi.load_config(CONFIGS / f"{name}.yaml")
    robot = cfg.robot.build()
    assert robot.nv > robot.m
    r = fdi.simulate(cfg, "accommodated", robot=robot)
    q = r.series["q"]
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all(q >= lo) and np.all(q <= hi)
    drift = np.abs(q[-1] - cfg.simulation.q0).max()
    assert drift < 0.5  # [rad]: the posture held while the hand moved the end effector
    assert np.linalg.norm(r.series["p"][-1] - r.series["p"][0]) > 0.02


def test_componentwise_bound_never_flags_a_healthy_run():
    cfg = fdi.load_config(CONFIGS / "panda.yaml", ["simulation.horizon=3.0"])
    assert cfg.observer.detection.componentwise
    s = fdi.simulate(cfg, "healthy").series
    ratio = s["residual"][1:] / s["threshold"][1:]  # sample 0: both are 0 (xhat = x)
    assert ratio.max() < 1.0 and ratio.max() > 0.1
