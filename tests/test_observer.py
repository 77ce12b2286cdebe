"""The PI fault observer: convergence, projection, dead zone, bounds, discretisation, and
the streaming interface a real loop calls."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fdi
from fdi.config.experiment import load_config

from .conftest import CONFIGS, assert_close

IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"
REAL = CONFIGS / "reyes_kelly.yaml"
DT = 1e-3


def test_observer_converges_without_uncertainty():
    # Section 4.2: with no uncertainty, e_x -> 0 implies e_w -> 0 (LaSalle)
    cfg = load_config(IDEAL, ["simulation.horizon=2.5", "fault.onset=0.5"])
    s = fdi.simulate(cfg, "fault", ideal=True).summary
    assert s.detected and s.detection_delay <= 0.010
    assert s.identification_error_final < 0.02  # [N], of |[10, 8]| = 12.8 N
    assert_close(s.fault_estimate_final, [10.0, 8.0], rtol=2e-3, atol=0.0)
    assert s.false_alarms == 0


def test_ungated_observer_also_converges_and_starts_at_zero():
    cfg = load_config(IDEAL, ["simulation.horizon=2.5", "fault.onset=0.5", "observer.gate=none"])
    r = fdi.simulate(cfg, "fault", ideal=True)
    assert_close(r.summary.fault_estimate_final, [10.0, 8.0], rtol=2e-3, atol=0.0)
    before = r.series["t"] < 0.5
    # with no dead zone, w follows the sampling residual alone before the fault: < 0.1 %
    assert np.abs(r.series["w"][before]).max() < 0.01


def test_detection_time_is_the_callers_sample_time():
    # the observer keeps no clock of its own: t = k dt exactly, not a running sum of dt
    cfg = load_config(REAL, ["simulation.horizon=0.3", "fault.onset=0.2"])
    s = fdi.simulate(cfg, "fault").summary
    k = round(s.detection_time / 1e-3)
    assert s.detection_time == k / 1000  # the double nearest the decimal time
    assert repr(s.detection_time) == f"0.{k:03d}".rstrip("0")


def _observer(assignments=()):
    cfg = load_config(REAL, list(assignments))
    robot = cfg.robot.build()
    return fdi.FaultObserver(robot, cfg.observer), robot, cfg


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
    tau = None
    for k in range(3000):
        # random motion, torques, and force readings with 1e6 N spikes
        f = rng.normal(0, 10.0, 2) + (1e6 * rng.choice([-1, 1], 2) if k % 7 == 0 else 0.0)
        est = obs.update(k * DT, q, v, tau, f)
        assert cfg.observer.projection.contains(est.w)
        assert np.all(np.isfinite(est.w))
        q = q + rng.normal(0, 1e-3, 2)
        v = rng.normal(0, 1.0, 2)
        tau = rng.normal(0, 50.0, 2)
    assert obs.alarm  # such input is a fault by any measure


def test_estimate_moves_only_outside_the_dead_zone():
    obs, robot, cfg = _observer(
        ["observer.gate=none", "observer.dead_zone={kind: constant, value: 0.05}"]
    )
    rng = np.random.default_rng(14)
    q, v = cfg.simulation.q0.copy(), np.zeros(2)
    inside = outside = 0
    tau = None
    for k in range(600):
        before = obs.w
        # gravity compensation plus a torque disturbance that is sometimes large
        f = rng.normal(0, 3.0, 2)
        est = obs.update(k * DT, q, v, tau, f)
        if k:
            if est.residual <= est.dead_zone:
                inside += 1
                assert not est.adapting
                np.testing.assert_array_equal(est.w, before)
            else:
                outside += 1
                assert est.adapting and not np.array_equal(est.w, before)
        tau = robot.gravity(q) + (rng.normal(0, 20.0, 2) if k % 50 < 5 else 0.0)
        q = q + rng.normal(0, 1e-5, 2)
    assert inside > 100 and outside > 20, (inside, outside)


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
    ratio = r.series["residual"][1:] / r.series["threshold"][1:]  # sample 0: both 0
    assert ratio.max() < 1.0, ratio.max()
    assert ratio.max() > 0.3  # and is not vacuous
    assert r.summary.false_alarms == 0 and r.summary.max_estimate_norm_before_fault == 0.0


def test_paper_threshold_filters_eq27_with_the_slowest_gain():
    obs, _robot, cfg = _observer(
        ["observer.dead_zone={kind: paper, upsilon: 0.01}", "observer.gate=none"]
    )
    q, v = cfg.simulation.q0.copy(), np.array([1.0, 1.0])  # both outside Upsilon: 10.0
    tau = None
    for k in range(200):
        est = obs.update(k * DT, q, v, tau, np.zeros(2))
        tau = np.zeros(2)
    # Eq. (25): epsilon -> omega / lambda_m = 10 / 200 = 0.05, the paper's constant
    lam_m = 200.0
    expected = 10.0 / lam_m * (1 - np.exp(-lam_m * DT * 199))
    assert est.dead_zone == pytest.approx(expected, rel=1e-12)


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
            f = np.concatenate([x[n:], acc0 + H @ (fs[k - 1] - ww)])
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


def _replay(robot, cfg, s):
    """The simulated run's samples through the streaming observer; its w and e per sample."""
    obs = fdi.FaultObserver(robot, cfg)
    w, e = [], []
    for k in range(len(s["t"])):
        obs.update(
            s["t"][k], s["q"][k], s["v"][k], s["tau"][k - 1] if k else None, s["f_measured"][k]
        )
        w.append(obs.w)
        e.append(obs.state.e.copy())
    return np.array(w), np.array(e)


def test_discrete_observer_matches_fine_step_continuous_integration():
    # the reference holds the force reading of the period's start, as the zero-order hold
    over = ["simulation.horizon=0.4", "fault.onset=0.1", "observer.gate=none"]
    # the PI observer alone, learning from the first sample (no momentum observer's gate)
    over.append("momentum_observer={enabled: false}")
    cfg = load_config(IDEAL, [*over, "observer.force_hold=zero_order"])
    run = fdi.simulate(cfg, "fault", ideal=True)
    robot = cfg.robot.build()
    s = run.series
    w_ref, e_ref = _continuous_reference(
        robot, cfg.observer, s["q"], s["v"], s["tau"], s["f_measured"], DT
    )
    w, e = _replay(robot, cfg.observer, s)
    np.testing.assert_array_equal(w, s["w"])  # the streaming observer is the simulated one
    # the figures of docs/paper.md ("Discrete time"), at the paper's Lambda and Gamma, dt =
    # 1 ms, through the fast rise after the fault (peak |e| 0.066)
    assert np.abs(w - w_ref).max() < 0.085  # [N], 0.7 % of |[10, 8]|
    assert np.abs(w[-1] - w_ref[-1]).max() < 1.5e-5  # 0.3 s after the onset
    assert np.abs(e - e_ref).max() < 1.05e-3


def test_linear_part_is_exact_at_the_papers_lambda():
    # with adaptation off, the discrete error is the continuous one to rounding
    cfg = load_config(
        IDEAL,
        [
            "simulation.horizon=0.15",
            "fault.onset=0.1",
            "observer.gate=none",
            "observer.gamma=1.0e-9",
            "observer.force_hold=zero_order",
        ],
    )
    s = fdi.simulate(cfg, "fault", ideal=True).series
    _, e_ref = _continuous_reference(
        cfg.robot.build(), cfg.observer, s["q"], s["v"], s["tau"], s["f_measured"], DT
    )
    assert_close(s["residual"], np.linalg.norm(e_ref, axis=1), rtol=0, atol=1e-9)


def test_an_unfaulted_axis_stays_unisolated():
    # UR5's fault directions are nearly isotropic (cond(S) = 3.8): w moves almost straight
    # to the fault, and the axes without one stay under the isolation level
    over = ["simulation.horizon=0.6", "fault.onset=0.3", "fault.value=[10.0, 0.0, 0.0]"]
    r = fdi.simulate(load_config(CONFIGS / "ur5.yaml", over), "fault", ideal=True)
    assert r.summary.detected and r.summary.isolated_axes == ["x"]
    assert np.abs(r.series["w"][:, 1:]).max() < 1.0


def test_detection_start_arms_the_alarm_late():
    # a constant threshold below the transient of the start: it alarms at once, unless the
    # alarm is armed only from detection_start (the paper's T)
    base = [
        "simulation.horizon=0.3",
        "fault.onset=0.2",
        "observer.detection={kind: constant, value: 1.0e-6}",
    ]
    early = fdi.simulate(load_config(REAL, base), "healthy").summary
    late = fdi.simulate(
        load_config(REAL, [*base, "observer.detection_start=0.5"]), "healthy"
    ).summary
    assert early.false_alarms >= 1 and late.false_alarms == 0


def test_gains_of_the_wrong_shape_are_refused():
    from dataclasses import replace

    cfg = load_config(REAL)
    bad = replace(cfg.observer, Lambda=np.ones(3))
    with pytest.raises(fdi.FdiError, match=r"observer gains: Lambda \(3,\) and Gamma"):
        fdi.FaultObserver(cfg.robot.build(), bad)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            (0.001, np.zeros(3), np.zeros(2), None, np.zeros(2)),
            "update: q has shape (3,), expected (2,)",
        ),
        (
            (0.001, np.zeros(2), np.zeros(2), np.zeros(1), np.zeros(2)),
            "update: tau has shape (1,), expected (2,)",
        ),
        ((0.001, np.zeros(2), np.zeros(2), None, 1.0), "update: f has shape (), expected (2,)"),
        (
            (0.0, np.zeros(2), np.zeros(2), None, np.zeros(2)),
            "update: t = 0.0 s is not after the previous sample's 0.0 s",
        ),
        (
            (float("nan"), np.zeros(2), np.zeros(2), None, np.zeros(2)),
            "update: t = nan, expected a finite time",
        ),
    ],
)
def test_update_refuses_bad_input_with_a_clear_message(args, message):
    obs, _, _ = _observer()
    obs.update(0.0, np.zeros(2), np.zeros(2), None, np.zeros(2))
    with pytest.raises(fdi.FdiError, match=re.escape(message)):
        obs.update(*args)


def test_a_non_finite_sample_is_skipped_and_flagged():
    obs, robot, cfg = _observer()
    q = cfg.simulation.q0
    obs.update(0.0, q, np.zeros(2), None, np.zeros(2))
    before = obs.state.e.copy(), obs.w
    est = obs.update(0.001, q, np.array([np.nan, 0.0]), robot.gravity(q), np.zeros(2))
    assert not est.valid and np.all(np.isfinite(est.w))
    np.testing.assert_array_equal(obs.state.e, before[0])
    est = obs.update(0.002, q, np.zeros(2), robot.gravity(q), np.array([np.inf, 0.0]))
    assert not est.valid
    est = obs.update(0.003, q, np.zeros(2), robot.gravity(q), np.zeros(2))
    assert est.valid and np.isfinite(est.residual)


def _feed(obs, s, ack_at=None):
    """Feed a run's samples to obs; acknowledge once at the first sample at or after ack_at
    [s]. Returns the estimates, and the state just after the acknowledgement."""
    out, acked = [], None
    for k in range(len(s["t"])):
        tau = s["tau"][k - 1] if k else None
        out.append(obs.update(s["t"][k], s["q"][k], s["v"][k], tau, s["f_measured"][k]))
        if ack_at is not None and acked is None and s["t"][k] >= ack_at:
            obs.acknowledge()
            acked = (k, obs.alarm, obs.detection_time, obs.w, obs.state.isolated.copy())
    return out, acked


def test_acknowledge_clears_the_alarm_and_keeps_the_estimate():
    cfg = load_config(IDEAL, ["simulation.horizon=0.8", "fault.onset=0.3"])
    r = fdi.simulate(cfg, "fault", ideal=True)
    obs = fdi.FaultObserver(cfg.robot.build(), cfg.observer)
    est, (_, alarm, det, w, isolated) = _feed(obs, r.series, ack_at=0.8)
    assert est[-1].alarm and np.linalg.norm(est[-1].w) > 10.0
    assert not alarm and det is None and not isolated.any()
    np.testing.assert_array_equal(w, est[-1].w)


@pytest.mark.parametrize("ack_at", [0.35, 0.6, 1.0])
def test_acknowledge_detects_a_fault_still_present_again(ack_at):
    """The shipped paper run (gate: detection), acknowledged at several times after the
    alarm: the bias still present is detected again on the next sample (persistence 1),
    and the estimate goes on as if nothing had been acknowledged (before, the closed gate
    froze it and the alarm never came back)."""
    cfg = load_config(CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=1.2", "fault.onset=0.3"])
    assert cfg.observer.gate == "detection" and cfg.observer.alarm.persistence == 1
    s = fdi.simulate(cfg, "fault").series
    robot = cfg.robot.build()
    plain, _ = _feed(fdi.FaultObserver(robot, cfg.observer), s)
    assert plain[-1].alarm and 0.3 <= plain[-1].detection_time < 0.31
    est, (k, alarm, _, _, _) = _feed(fdi.FaultObserver(robot, cfg.observer), s, ack_at)
    assert est[k].alarm and not alarm  # cleared by the acknowledgement
    assert est[k + 1].alarm and est[k + 1].detection_time == pytest.approx(s["t"][k + 1], abs=1e-12)
    assert est[-1].isolated.all()
    np.testing.assert_allclose(est[-1].w, plain[-1].w, rtol=0.0, atol=1e-9)


def test_acknowledge_without_an_alarm_changes_nothing():
    cfg = load_config(CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=0.5", "fault.onset=0.3"])
    s = fdi.simulate(cfg, "fault").series
    robot = cfg.robot.build()
    plain, _ = _feed(fdi.FaultObserver(robot, cfg.observer), s)
    early, _ = _feed(fdi.FaultObserver(robot, cfg.observer), s, ack_at=0.1)
    assert [e.detection_time for e in early][-1] == plain[-1].detection_time
    np.testing.assert_array_equal(early[-1].w, plain[-1].w)


def test_observer_from_the_robot_and_observer_sections_alone(tmp_path):
    import yaml

    data = yaml.safe_load((CONFIGS / "panda.yaml").read_text())
    path = tmp_path / "panda_observer.yaml"
    path.write_text(yaml.safe_dump({"robot": data["robot"], "observer": data["observer"]}))
    assert "simulation" not in path.read_text() and "controller" not in path.read_text()
    obs = fdi.FaultObserver.from_config(
        path, ["observer.posture=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]"]
    )
    full = fdi.load_config(CONFIGS / "panda.yaml")
    assert_close(obs.cfg.Gamma, full.observer.Gamma, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(obs.cfg.Lambda, full.observer.Lambda)
    est = obs.update(0.0, full.simulation.q0, np.zeros(7), None, np.zeros(3))
    assert est.residual == 0.0 and not est.alarm


def test_passive_observers_run_beside_the_active_one():
    cfg = load_config(IDEAL, ["simulation.horizon=0.6", "fault.onset=0.3"])
    same = cfg.observer
    slow = load_config(IDEAL, ["observer.gamma=[100.0, 100.0]"]).observer
    r = fdi.simulate(cfg, "accommodated", ideal=True, passive=[same, slow])
    twin, other = r.passive
    assert twin.detection_time == r.summary.detection_time
    np.testing.assert_array_equal(twin.w, r.summary.fault_estimate_final)
    # the passive observer with a small Gamma is slower, and changed nothing in the loop
    assert np.linalg.norm(other.w - [10.0, 8.0]) > 1.0
    alone = fdi.simulate(cfg, "accommodated", ideal=True)
    np.testing.assert_array_equal(alone.series["tau"], r.series["tau"])
