"""The PI fault observer: convergence, projection, dead zone, bounds and discretisation."""

from __future__ import annotations

import numpy as np
import pytest

import fdi
from fdi.config import load_config

from .conftest import CONFIGS

IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"
REAL = CONFIGS / "reyes_kelly.yaml"


def test_observer_converges_without_uncertainty():
    # Section 4.2: with no uncertainty, e_x -> 0 implies e_w -> 0 (LaSalle)
    cfg = load_config(IDEAL, ["simulation.horizon=2.5", "fault.onset=0.5"])
    s = fdi.simulate(cfg, "fault", ideal=True).summary
    assert s["detected"] and s["detection_delay"] <= 0.010
    assert s["identification_error_final"] < 0.02  # [N], of |[10, 8]| = 12.8 N
    np.testing.assert_allclose(s["fault_estimate_final"], [10.0, 8.0], rtol=2e-3)
    assert s["false_alarms"] == 0


def test_ungated_observer_also_converges_and_starts_at_zero():
    cfg = load_config(IDEAL, ["simulation.horizon=2.5", "fault.onset=0.5", "observer.gate=none"])
    r = fdi.simulate(cfg, "fault", ideal=True)
    np.testing.assert_allclose(r.summary["fault_estimate_final"], [10.0, 8.0], rtol=2e-3)
    before = r.series["t"] < 0.5
    # with no dead zone, w follows the sampling residual alone before the fault: < 0.1 %
    assert np.abs(r.series["w"][before]).max() < 0.01


def _observer(assignments=(), robot=None):
    cfg = load_config(REAL, list(assignments))
    robot = robot or cfg.robot.build()
    return fdi.FaultObserver(robot, cfg.observer, cfg.simulation.dt), robot, cfg


@pytest.mark.parametrize(
    "projection",
    ["{kind: box, lower: [-20.0, -5.0], upper: [15.0, 5.0]}", "{kind: ball, radius: 12.0}"],
)
def test_estimate_stays_in_the_fault_set_under_any_input(projection):
    obs, _robot, cfg = _observer(
        [
            f"observer.projection={projection}",
            "observer.gate=none",
            "observer.dead_zone={kind: constant, value: 0.0}",
        ]
    )
    rng = np.random.default_rng(13)
    q, v = cfg.simulation.q0.copy(), np.zeros(2)
    tau, f = np.zeros(2), np.zeros(2)
    for k in range(3000):
        est = obs.update(q, v, tau, f)
        if cfg.observer.projection == "box":
            assert np.all(est.w >= cfg.observer.lower - 1e-12)
            assert np.all(est.w <= cfg.observer.upper + 1e-12)
        else:
            assert np.linalg.norm(est.w) <= cfg.observer.radius * (1 + 1e-12)
        assert np.all(np.isfinite(est.w))
        # random motion, torques, and force readings with 1e6 N spikes
        q = q + rng.normal(0, 1e-3, 2)
        v = rng.normal(0, 1.0, 2)
        tau = rng.normal(0, 50.0, 2)
        f = rng.normal(0, 10.0, 2) + (1e6 * rng.choice([-1, 1], 2) if k % 7 == 0 else 0.0)
    assert obs.alarm  # such input is a fault by any measure


def test_estimate_is_frozen_inside_the_dead_zone():
    obs, robot, cfg = _observer(
        ["observer.gate=none", "observer.dead_zone={kind: constant, value: 0.3}"]
    )
    rng = np.random.default_rng(14)
    q, v = cfg.simulation.q0.copy(), np.zeros(2)
    w_frozen = None
    inside = 0
    for _ in range(500):
        before = obs.w.copy()
        est = obs.update(q, v, robot.gravity(q), rng.normal(0, 3.0, 2))
        if est.residual <= est.dead_zone:
            inside += 1
            assert not est.adapting
            np.testing.assert_array_equal(est.w, before)
            w_frozen = est.w
        q = q + rng.normal(0, 1e-4, 2)
    assert inside > 400 and w_frozen is not None
    np.testing.assert_array_equal(obs.w, np.zeros(2))  # never left the dead zone


@pytest.mark.parametrize(
    "assignments",
    [
        [],  # Coulomb friction, declared as per-joint torque bounds
        ["plant.mass_scale=1.05", "observer.uncertainty.mass_error=0.05"],
        [
            "plant.mass_scale=0.95",
            "observer.uncertainty.mass_error=0.05",
            "trajectory={kind: circle, radius: 0.05, frequency: 0.5}",
        ],
    ],
)
def test_bound_threshold_bounds_the_residual_when_healthy(assignments):
    cfg = load_config(REAL, ["simulation.horizon=4.0", *assignments])
    r = fdi.simulate(cfg, "healthy")
    ratio = r.series["residual"] / r.series["threshold"]
    assert ratio.max() < 1.0, ratio.max()
    assert ratio.max() > 0.3  # and is not vacuous
    assert r.summary["false_alarms"] == 0 and r.summary["max_estimate_norm_before_fault"] == 0.0


def test_paper_threshold_filters_eq27_with_the_slowest_gain():
    obs, _robot, cfg = _observer(
        ["observer.dead_zone={kind: paper, upsilon: 0.01}", "observer.gate=none"]
    )
    q, v = cfg.simulation.q0.copy(), np.array([1.0, 1.0])  # both outside Upsilon: 10.0
    for _ in range(200):
        est = obs.update(q, v, np.zeros(2), np.zeros(2))
    # Eq. (25): epsilon -> omega / lambda_m = 10 / 200 = 0.05, the paper's constant
    lam_m, dt = 200.0, 1e-3
    expected = 10.0 / lam_m * (1 - np.exp(-lam_m * dt * 199))
    assert est.dead_zone == pytest.approx(expected, rel=1e-9)


def _continuous_reference(robot, cfg, qs, vs, taus, fs, dt, substeps=200):
    """RK4 of Eq. (13) + (17) (no dead zone, no projection) between the samples, with the
    measured state a first-order hold and u, f_hat and the model terms a zero-order hold."""
    lam = np.asarray(cfg.Lambda)
    n = robot.nv
    Gamma = np.asarray(cfg.Gamma)
    xhat = np.concatenate([qs[0], vs[0]])
    w = np.zeros(robot.m)
    out_w, out_e = [w.copy()], [np.zeros(2 * n)]
    h = dt / substeps
    for k in range(1, len(qs)):
        T = robot.terms(qs[k - 1], vs[k - 1])
        x0 = np.concatenate([qs[k - 1], vs[k - 1]])
        x1 = np.concatenate([qs[k], vs[k]])
        acc0 = T.Minv @ (taus[k - 1] - T.bias)
        H = -T.Minv @ T.J.T  # velocity block of h(x)

        def rhs(s, z, x0=x0, x1=x1, acc0=acc0, H=H, k=k):
            xh, ww = z[: 2 * n], z[2 * n :]
            x = x0 + (x1 - x0) * (s / dt)
            v_lin = x[n:]
            f = np.concatenate([v_lin, acc0 + H @ (fs[k - 1] - ww)])
            e = x - xh
            return np.concatenate([lam * e + f, -Gamma @ (H.T @ e[n:])])

        z = np.concatenate([xhat, w])
        for i in range(substeps):
            s = i * h
            k1 = rhs(s, z)
            k2 = rhs(s + h / 2, z + h / 2 * k1)
            k3 = rhs(s + h / 2, z + h / 2 * k2)
            k4 = rhs(s + h, z + h * k3)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xhat, w = z[: 2 * n], z[2 * n :]
        out_w.append(w.copy())
        out_e.append(x1 - xhat)
    return np.array(out_w), np.array(out_e)


def test_discrete_observer_matches_fine_step_continuous_integration():
    cfg = load_config(IDEAL, ["simulation.horizon=0.4", "fault.onset=0.1", "observer.gate=none"])
    run = fdi.simulate(cfg, "fault", ideal=True)
    robot = cfg.robot.build()
    s = run.series
    dt = cfg.simulation.dt
    w_ref, e_ref = _continuous_reference(
        robot, cfg.observer, s["q"], s["v"], s["tau"], s["f_measured"], dt
    )
    # replay the same samples through the streaming observer and keep its state e = x - xhat
    obs = fdi.FaultObserver(robot, cfg.observer, dt)
    w, e = [], []
    for k in range(len(s["t"])):
        prev = (s["tau"][k - 1], s["f_measured"][k - 1]) if k else (None, None)
        obs.update(s["q"][k], s["v"][k], *prev)
        w.append(obs.w.copy())
        e.append(np.concatenate([obs.e_q, obs.e_v]))
    np.testing.assert_array_equal(np.array(w), s["w"])  # the replay is the simulated run
    # at the paper's Lambda and Gamma, dt = 1 ms, through the fast rise after the fault:
    # within 1 % of |[10, 8]| N at every sample, and 1e-4 N once settled
    np.testing.assert_allclose(np.array(w), w_ref, atol=0.01 * np.hypot(10.0, 8.0))
    assert np.abs(np.array(w)[-1] - w_ref[-1]).max() < 1e-4
    np.testing.assert_allclose(np.array(e), e_ref, atol=2e-3)  # peak |e| is 0.066


def test_linear_part_is_exact_at_the_papers_lambda():
    # with adaptation off, the discrete error is the continuous one to rounding
    cfg = load_config(
        IDEAL,
        [
            "simulation.horizon=0.15",
            "fault.onset=0.1",
            "observer.gate=none",
            "observer.gamma=1.0e-9",
        ],
    )
    s = fdi.simulate(cfg, "fault", ideal=True).series
    _, e_ref = _continuous_reference(
        cfg.robot.build(), cfg.observer, s["q"], s["v"], s["tau"], s["f_measured"], 1e-3
    )
    np.testing.assert_allclose(s["residual"], np.linalg.norm(e_ref, axis=1), rtol=0, atol=1e-9)


def test_gains_of_the_wrong_shape_are_a_config_error():
    from dataclasses import replace

    cfg = load_config(REAL)
    bad = replace(cfg.observer, Lambda=np.ones(3))
    with pytest.raises(fdi.ConfigError, match=r"observer gains: Lambda \(3,\) and Gamma"):
        fdi.FaultObserver(cfg.robot.build(), bad, 1e-3)
