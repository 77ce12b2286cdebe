"""Impedance control (Section 3): objective (5), the filter, potentials, singularities, n > m."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete

import fdi
from fdi.config.experiment import load_config
from fdi.control.impedance_controller import ImpedanceController
from fdi.control.impedance_filter import ImpedanceFilter
from fdi.control.trajectory import Reference

from .conftest import CONFIGS, assert_close

IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"


def test_objective_5_on_an_exact_model():
    # exact model, no fault: xi obeys Md xi'' + Kv xi' + Kp xi = 0 (Eqs. 9-11), so a 1 cm
    # step of p_d decays exactly like that second-order system
    cfg = load_config(
        IDEAL,
        ["simulation.horizon=1.0", "trajectory.offset=[0.01, 0.0]", "interaction={kind: none}"],
    )
    r = fdi.simulate(cfg, "healthy", ideal=True)
    t, xi = r.series["t"], r.series["xi_true"][:, 0]
    md, kp, kv = 2.0, 5000.0, 200.0  # the shipped values: critically damped, wn = 50 rad/s
    wn = np.sqrt(kp / md)
    assert kv == pytest.approx(2 * md * wn)
    expected = 0.01 * (1 + wn * t) * np.exp(-wn * t)  # xi(0) = 0.01, xi'(0) = 0
    assert_close(xi, expected, rtol=0.0, atol=1e-4)  # the 1 ms torque hold: 1 % lag
    # the sampled-data loop exactly: xi'' = -(kp xi_k + kv xi'_k) / md held over each period
    dt = cfg.simulation.dt
    gain = np.array([[kp, kv]]) / md
    step = np.array([[1.0, dt], [0.0, 1.0]]) - np.array([[0.5 * dt * dt], [dt]]) @ gain
    z, sampled = np.array([0.01, 0.0]), []
    for _ in t:
        sampled.append(z[0])
        z = step @ z
    assert_close(xi, sampled, rtol=0.0, atol=1e-6)  # M(q) moves within a period: 1e-4
    assert np.linalg.norm(r.series["xi_true"][-1]) < 1e-9


def test_objective_5_with_interaction_force():
    cfg = load_config(IDEAL, ["simulation.horizon=3.0"])
    r = fdi.simulate(cfg, "healthy", ideal=True)
    xi = np.linalg.norm(r.series["xi_true"], axis=1)
    # the arm yields as the impedance filter prescribes; what is left (4 um) is the force
    # changing within a period while the torque is held
    assert xi.max() < 1e-5
    # and it did move: p_f reached Kd^-1 f at the slow force
    moved = np.linalg.norm(r.series["p"][-1] - r.series["p"][0])
    assert moved > 0.04  # Kd^-1 30 tanh(0.6) = 32 mm per axis


def test_impedance_filter_is_the_exact_zoh_discretisation():
    Md, Bd, Kd = np.diag([2.0, 3.0]), np.diag([60.0, 40.0]), np.diag([500.0, 300.0])
    dt = 1e-3
    flt = ImpedanceFilter(Md, Bd, Kd, dt)
    A = np.block(
        [[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(Md, Kd), -np.linalg.solve(Md, Bd)]]
    )
    B = np.vstack([np.zeros((2, 2)), np.linalg.inv(Md)])
    Ad, Bz, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), dt, method="zoh")
    assert_close(flt.Ad, Ad, rtol=0.0, atol=1e-12)
    assert_close(flt.Bz, Bz, rtol=0.0, atol=1e-14)
    f = np.array([30.0, -10.0])
    for _ in range(5000):
        flt.step(f)
    assert_close(flt.p, np.linalg.solve(Kd, f), rtol=1e-6, atol=0.0)  # static gain Kd^-1
    assert_close(flt.ddp(f), 0.0, rtol=0.0, atol=1e-6)


def _controller(robot, assignments=()):
    cfg = load_config(IDEAL, list(assignments))
    return ImpedanceController(robot, cfg.controller, 1e-3, robot.neutral()), cfg


def test_singularity_is_damped_and_flagged(reyes_kelly):
    ctrl, _ = _controller(reyes_kelly)
    zero2 = np.zeros(2)
    ref = Reference(np.array([0.1, -0.8]), zero2, zero2)
    v = zero2
    out_far = ctrl.step(
        np.array([-0.5, 1.5]), v, reyes_kelly.terms(np.array([-0.5, 1.5]), v), ref, zero2, zero2
    )
    assert not out_far.singular
    q = np.array([0.2, 1e-4])  # stretched out: J loses rank
    ctrl.reset()
    out = ctrl.step(q, v, reyes_kelly.terms(q, v), ref, zero2, zero2)
    assert out.singular and out.sigma_min < 1e-3
    assert np.all(np.isfinite(out.tau)) and np.abs(out.tau).max() < 1e4


def test_torque_limit_clips_and_flags(reyes_kelly):
    ctrl, _ = _controller(reyes_kelly, ["controller.torque_limit=[5.0, 1.0]"])
    q, v = np.array([-0.5, 1.5]), np.zeros(2)
    ref = Reference(np.array([0.3, -0.5]), np.zeros(2), np.zeros(2))  # far away: big torque
    out = ctrl.step(q, v, reyes_kelly.terms(q, v), ref, np.zeros(2), np.zeros(2))
    assert out.saturated
    np.testing.assert_array_equal(np.abs(out.tau), [5.0, 1.0])


def test_redundant_arm_meets_the_task_and_the_null_space_leaves_it_alone():
    robot = fdi.load_robot("panda")
    cfg = load_config(CONFIGS / "reyes_kelly_ideal.yaml")
    from dataclasses import replace

    ctl_cfg = replace(
        cfg.controller,
        Md=np.eye(3) * 2.0,
        Bd=np.eye(3) * 60.0,
        Kd=np.eye(3) * 500.0,
        Kp=np.eye(3) * 5000.0,
        Kv=np.eye(3) * 200.0,
        null_stiffness=20.0,
        null_damping=5.0,
    )
    rng = np.random.default_rng(16)
    q = robot.random_configuration(rng, margin=0.3)
    v = rng.normal(0, 0.5, robot.nv)
    T = robot.terms(q, v)
    ref = Reference(T.p + 0.01, np.zeros(3), np.zeros(3))
    posture = robot.random_configuration(rng, margin=0.3)
    results = []
    for k_null in (0.0, 20.0):
        ctrl = ImpedanceController(robot, replace(ctl_cfg, null_stiffness=k_null), 1e-3, posture)
        out = ctrl.step(q, v, T, ref, np.zeros(3), np.zeros(3))
        qdd = robot.forward_dynamics(q, v, out.tau - T.friction)
        results.append((qdd, out))
        # the task acceleration is a of Eq. (10), whatever the null-space term does
        a = T.J @ qdd + T.Jdot_v
        expected = ref.ddp + np.linalg.solve(ctl_cfg.Md, ctl_cfg.Kp @ out.xi + ctl_cfg.Kv @ out.dxi)
        assert_close(a, expected, rtol=0.0, atol=1e-8)
    # and the posture term does change the joint motion
    assert np.abs(results[0][0] - results[1][0]).max() > 1e-3


def test_correcting_the_feedforward_is_what_removes_the_fault():
    # Section 4.3 names only the impedance filter; with J^T f left on the faulty reading,
    # the inverse dynamics keeps pushing with J^T delta_f (docs/paper.md, values left open)
    over = ["simulation.horizon=3.0", "fault.onset=0.5"]  # w settles along the slow direction
    both = fdi.simulate(load_config(IDEAL, over), "accommodated", ideal=True).summary
    filt = load_config(IDEAL, [*over, "accommodation.correct_feedforward=false"])
    only = fdi.simulate(filt, "accommodated", ideal=True).summary
    none = fdi.simulate(filt, "fault", ideal=True).summary
    assert both.impedance_error_final < 5e-5  # [m]: accommodated (10 um)
    assert only.impedance_error_final > 100 * both.impedance_error_final  # 9.8 mm
    assert only.identification_error_final < 0.01  # [N]: w itself is right in both
    assert none.impedance_error_rms_after_fault > both.impedance_error_rms_after_fault


def test_activation_always_accommodates_from_the_first_sample():
    # the paper's policy alone: with the momentum observer, only a confirmed sensor fault is
    # accommodated, whichever the activation (tests/test_contact.py)
    over = [
        "simulation.horizon=0.6",
        "fault.onset=0.3",
        "accommodation.activation=always",
        "momentum_observer={enabled: false}",
    ]
    r = fdi.simulate(load_config(IDEAL, [*over, "observer.gate=none"]), "accommodated", ideal=True)
    assert r.series["accommodating"].all()
    after = fdi.simulate(load_config(IDEAL, [*over[:2], over[3]]), "accommodated", ideal=True)
    assert not after.series["accommodating"][r.series["t"] < 0.3].any()
    assert after.series["accommodating"][-1]
