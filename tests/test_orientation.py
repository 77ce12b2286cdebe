"""Orientation task axes: Jacobian rows, the log-map error, and the scheme on a 6-D task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import fdi

from .conftest import CONFIGS, assert_close, random_states, tangent_basis

EPS = 1e-6


@pytest.fixture(scope="module", params=["ur5", "panda", "kinova"])
def posed(request):
    return fdi.load_robot(request.param, task="xyzrpy")


def _rotation_rate_fd(robot, q, direction):
    """World-frame angular velocity from finite differences of R along the manifold."""
    Rp = robot.ee_rotation(robot.integrate(q, direction, EPS))
    Rm = robot.ee_rotation(robot.integrate(q, direction, -EPS))
    return pin.log3(Rp @ Rm.T) / (2 * EPS)


def test_angular_jacobian_rows_match_finite_differences_of_the_rotation(posed):
    for q, _, _ in random_states(posed, 4, seed=21):
        J = posed.jacobian(q)
        for i, e in enumerate(tangent_basis(posed)):
            assert_close(_rotation_rate_fd(posed, q, e), J[3:, i], rtol=0.0, atol=1e-6)


def test_angular_jdot_v_matches_finite_differences(posed):
    for q, v, _ in random_states(posed, 4, seed=22):
        Jp = posed.jacobian(posed.integrate(q, v, EPS))
        Jm = posed.jacobian(posed.integrate(q, v, -EPS))
        expected = (Jp - Jm) / (2 * EPS) @ v
        assert_close(posed.jacobian_dot_v(q, v), expected, rtol=0.0, atol=1e-5)


def test_task_error_is_the_log_map_of_the_rotation_error(posed):
    q = random_states(posed, 1, seed=23)[0][0]
    T = posed.terms(q, np.zeros(posed.nv))
    delta = np.array([0.3, -0.2, 0.5])
    R_d = pin.exp3(delta) @ T.R
    p_d = T.p.copy()
    p_d[:3] += [0.01, -0.02, 0.03]
    cfg = fdi.load_config(CONFIGS / "ur5.yaml")
    ctrl = fdi.ImpedanceController(posed, _six(cfg.controller), 1e-3, q)
    zero = np.zeros(6)
    err = ctrl.step(q, np.zeros(posed.nv), T, fdi.Reference(p_d, zero, zero, R_d), zero, zero).error
    assert_close(err[:3], [0.01, -0.02, 0.03], rtol=0.0, atol=1e-12)
    assert_close(err[3:], delta, rtol=0.0, atol=1e-12)  # exact, not a small-angle guess


def _six(ctrl):
    """The UR5 config's controller in a 6-D task (the gains are per axis)."""
    from dataclasses import replace

    return replace(
        ctrl,
        Md=np.eye(6) * 2.0,
        Bd=np.eye(6) * 60.0,
        Kd=np.eye(6) * 500.0,
        Kp=np.eye(6) * 5000.0,
        Kv=np.eye(6) * 200.0,
    )


def _pose_config(extra=()):
    return fdi.load_config(
        CONFIGS / "ur5.yaml",
        [
            "robot.task=xyzrpy",
            "interaction={kind: tanh, amplitude: [20.0, 15.0, -10.0, 1.0, 1.0, 1.0], rate: 0.2}",
            "fault={kind: bias, onset: 0.5, value: [10.0, 8.0, -6.0, 1.0, -0.5, 0.5]}",
            *extra,
        ],
    )


def test_objective_5_for_a_rotation_step_on_an_exact_model():
    # a 0.02 rad step of the desired orientation about z decays as the sampled-data
    # second-order system of the impedance error (tests/test_controller.py): the log map's
    # derivative is the identity up to O(|e|), 1 % at this size (measured: 0.2 %)
    cfg = _pose_config(
        [
            "simulation.horizon=0.5",
            "interaction={kind: none}",
            "trajectory.offset=[0.0, 0.0, 0.0, 0.0, 0.0, 0.02]",
        ]
    )
    r = fdi.simulate(cfg, "healthy", ideal=True)
    md, kp, kv, dt = 2.0, 5000.0, 200.0, cfg.simulation.dt
    step = (
        np.array([[1.0, dt], [0.0, 1.0]])
        - np.array([[0.5 * dt * dt], [dt]]) @ np.array([[kp, kv]]) / md
    )
    z, sampled = np.array([0.02, 0.0]), []
    for _ in r.series["t"]:
        sampled.append(z[0])
        z = step @ z
    assert_close(r.series["xi_true"][:, 5], sampled, rtol=0.0, atol=1e-4)  # 0.5 % of it
    assert np.abs(r.series["xi_true"][-1]).max() < 1e-6


def test_wrench_bias_is_identified_on_a_six_axis_task():
    cfg = _pose_config(["simulation.horizon=2.0"])
    s = fdi.simulate(cfg, "accommodated", ideal=True).summary
    assert s.detected and s.detection_delay <= 0.005
    assert_close(s.fault_estimate_final, [10.0, 8.0, -6.0, 1.0, -0.5, 0.5], rtol=0.02, atol=0.01)
    assert {"x", "y", "z", "rx"} <= set(s.isolated_axes)


def test_moving_rotation_entries_are_refused():
    with pytest.raises(
        fdi.ConfigError,
        match=r"trajectory.amplitude: rotation entries \[3, 4, 5\] are held \(R_d = exp3",
    ):
        _pose_config(["trajectory={kind: sine, amplitude: 0.01, frequency: 0.5}"])
