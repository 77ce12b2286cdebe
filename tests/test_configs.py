"""Every shipped config: it loads, a short run stays finite, and in the ideal variant the
estimate converges. Short horizons keep this fast (about 1 s per config)."""

from __future__ import annotations

import numpy as np
import pytest

import fdi

from .conftest import CONFIGS

ALL = sorted(CONFIGS.glob("*.yaml"))
ARMS = [p for p in ALL if not p.stem.startswith("reyes_kelly")]


def test_the_shipped_arms_are_there():
    assert {p.stem for p in ARMS} >= {"panda", "ur5", "kinova", "z1"}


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
    np.testing.assert_allclose(s.fault_estimate_final, cfg.fault.value, rtol=0.02)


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
