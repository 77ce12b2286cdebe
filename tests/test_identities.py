"""Algorithm identities on several arms, in the spirit of Pinocchio's own unit tests.

Finite differences move along the joint manifold with pin.integrate (Robot.integrate), so
the Kinova arm, whose continuous joints store cos/sin (nq = 9, nv = 6), is covered too.
Central differences with step 1e-6 have truncation error ~1e-12 and rounding ~1e-10.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .conftest import URDF, assert_close, random_states, tangent_basis

EPS = 1e-6
FD_TOL = 1e-6


def _fd(fn, robot, q, direction):
    """Central difference of fn along direction (nv,) at q, on the manifold."""
    plus = fn(robot.integrate(q, direction, EPS))
    minus = fn(robot.integrate(q, direction, -EPS))
    return (plus - minus) / (2 * EPS)


def test_sizes_match_an_independent_reading_of_the_urdf(arm):
    # yourdfpy reads the URDF as written: each moving joint not locked is one velocity, a
    # continuous one two configuration coordinates (cos, sin) and a bounded one one
    import yourdfpy

    from fdi.model.robot_data import robot_data_dir

    path = {
        "reyes_kelly": URDF,
        "panda": robot_data_dir() / "panda_description/urdf/panda.urdf",
        "ur5": robot_data_dir() / "ur_description/urdf/ur5_robot.urdf",
        "kinova": robot_data_dir() / "kinova_description/robots/kinova.urdf",
    }[arm.name]
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    kept = set(arm.model.names[1:])
    moving = [j for j in urdf.robot.joints if j.type != "fixed" and j.name in kept]
    locked = [j.name for j in urdf.robot.joints if j.type != "fixed" and j.name not in kept]
    assert arm.nv == len(moving)
    assert arm.nq == sum(2 if j.type == "continuous" else 1 for j in moving)
    assert locked == (["panda_finger_joint1", "panda_finger_joint2"] if arm.name == "panda" else [])
    q = arm.neutral()
    assert q.shape == (arm.nq,) and arm.jacobian(q).shape == (arm.m, arm.nv)


def test_mass_matrix_is_symmetric_positive_definite_and_inverse(arm):
    for q, _, _ in random_states(arm, 10, seed=3):
        M = arm.mass_matrix(q)
        assert_close(M, M.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0
        T = arm.terms(q, np.zeros(arm.nv))
        assert_close(T.Minv @ T.M, np.eye(arm.nv), rtol=0, atol=1e-9)


def test_coriolis_vanishes_at_rest_and_mdot_minus_2c_is_skew(arm):
    for q, v, _ in random_states(arm, 6, seed=4):
        assert_close(arm.coriolis_matrix(q, np.zeros(arm.nv)), 0.0, rtol=0.0, atol=1e-14)
        Mdot = _fd(arm.mass_matrix, arm, q, v)
        N = Mdot - 2 * arm.coriolis_matrix(q, v)
        scale = max(1.0, np.abs(Mdot).max())
        assert_close(N + N.T, 0.0, rtol=0.0, atol=FD_TOL * scale)


def test_nonlinear_effects_and_forward_dynamics_agree_with_rnea(arm):
    for q, v, a in random_states(arm, 6, seed=5):
        T = arm.terms(q, v)
        assert_close(T.nle, arm.coriolis_matrix(q, v) @ v + arm.gravity(q), rtol=1e-10, atol=1e-10)
        tau = pin.rnea(arm.model, arm.data, q, v, a)
        assert_close(T.M @ a + T.nle, tau, rtol=1e-10, atol=1e-9)
        assert_close(arm.forward_dynamics(q, v, tau), a, rtol=1e-8, atol=1e-8)


def test_jacobian_matches_finite_differences_of_position(arm):
    for q, _, _ in random_states(arm, 5, seed=6):
        J = arm.jacobian(q)
        for i, e in enumerate(tangent_basis(arm)):
            assert_close(_fd(arm.ee_position, arm, q, e), J[:, i], rtol=0.0, atol=FD_TOL)


def test_jacobian_dot_v_matches_finite_differences_of_jacobian(arm):
    for q, v, _ in random_states(arm, 5, seed=7):
        expected = _fd(arm.jacobian, arm, q, v) @ v
        assert_close(arm.jacobian_dot_v(q, v), expected, rtol=0.0, atol=1e-5)


def test_terms_equal_the_single_calls(arm):
    for q, v, _ in random_states(arm, 3, seed=8):
        T = arm.terms(q, v)
        assert_close(T.M, arm.mass_matrix(q), rtol=0.0, atol=1e-12)
        assert_close(T.p, arm.ee_position(q), rtol=0.0, atol=1e-14)
        assert_close(T.J, arm.jacobian(q), rtol=0.0, atol=1e-14)
        assert_close(T.Jdot_v, arm.jacobian_dot_v(q, v), rtol=0.0, atol=1e-12)
        p, J = arm.kinematics(q)
        assert_close(p, T.p, rtol=0.0, atol=1e-14)
        assert_close(J, T.J, rtol=0.0, atol=1e-14)
        # the arrays of one call survive the next
        M_before = T.M.copy()
        arm.terms(*random_states(arm, 1, seed=9)[0][:2])
        np.testing.assert_array_equal(T.M, M_before)


def test_integrate_and_difference_match_pinocchio(arm):
    for q, v, _ in random_states(arm, 5, seed=10):
        q1 = arm.integrate(q, v, 0.01)
        assert_close(q1, pin.integrate(arm.model, q, v * 0.01), rtol=0.0, atol=1e-14)
        assert_close(arm.difference(q, q1), v * 0.01, rtol=0.0, atol=1e-12)


def test_random_configuration_is_seeded_and_within_limits(arm):
    a = arm.random_configuration(np.random.default_rng(11))
    b = arm.random_configuration(np.random.default_rng(11))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(a)) and a.shape == (arm.nq,)
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo) & (hi - lo < 10.0)
    assert np.all(a[bounded] >= lo[bounded]) and np.all(a[bounded] <= hi[bounded])


def test_mass_scale_scales_inertia_and_gravity(arm):
    heavy = arm.with_mass_scale(1.05)
    q = random_states(arm, 1, seed=12)[0][0]
    assert_close(heavy.mass_matrix(q), 1.05 * arm.mass_matrix(q), rtol=1e-12, atol=0.0)
    assert_close(heavy.gravity(q), 1.05 * arm.gravity(q), rtol=1e-12, atol=1e-12)
