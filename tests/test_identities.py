"""Algorithm identities on several arms, in the spirit of Pinocchio's own unit tests.

Finite differences move along the joint manifold with pin.integrate (Robot.integrate), so
the Kinova arm, whose continuous joints store cos/sin (nq = 9, nv = 6), is covered too.
Central differences with step 1e-6 have truncation error ~1e-12 and rounding ~1e-10.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .conftest import random_states, tangent_basis

EPS = 1e-6
FD_TOL = 1e-6


def _fd(fn, robot, q, direction):
    """Central difference of fn along direction (nv,) at q, on the manifold."""
    plus = fn(robot.integrate(q, direction, EPS))
    minus = fn(robot.integrate(q, direction, -EPS))
    return (plus - minus) / (2 * EPS)


def test_dimensions(arm):
    assert arm.m == 3 or arm.name == "reyes_kelly"
    q = arm.neutral()
    assert q.shape == (arm.nq,)
    assert arm.jacobian(q).shape == (arm.m, arm.nv)
    if arm.name == "kinova":
        assert (arm.nq, arm.nv) == (9, 6)
    if arm.name == "panda":
        assert (arm.nq, arm.nv) == (7, 7)  # fingers locked


def test_mass_matrix_is_symmetric_positive_definite_and_inverse(arm):
    for q, _, _ in random_states(arm, 10, seed=3):
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0
        T = arm.terms(q, np.zeros(arm.nv))
        np.testing.assert_allclose(T.Minv @ T.M, np.eye(arm.nv), rtol=0, atol=1e-9)


def test_coriolis_vanishes_at_rest_and_mdot_minus_2c_is_skew(arm):
    for q, v, _ in random_states(arm, 6, seed=4):
        np.testing.assert_allclose(arm.coriolis_matrix(q, np.zeros(arm.nv)), 0.0, atol=1e-14)
        Mdot = _fd(arm.mass_matrix, arm, q, v)
        N = Mdot - 2 * arm.coriolis_matrix(q, v)
        scale = max(1.0, np.abs(Mdot).max())
        np.testing.assert_allclose(N + N.T, 0.0, atol=FD_TOL * scale)


def test_nonlinear_effects_and_forward_dynamics_agree_with_rnea(arm):
    for q, v, a in random_states(arm, 6, seed=5):
        T = arm.terms(q, v)
        np.testing.assert_allclose(
            T.nle, arm.coriolis_matrix(q, v) @ v + arm.gravity(q), rtol=1e-10, atol=1e-10
        )
        tau = pin.rnea(arm.model, arm.data, q, v, a)
        np.testing.assert_allclose(T.M @ a + T.nle, tau, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(arm.forward_dynamics(q, v, tau), a, rtol=1e-8, atol=1e-8)


def test_jacobian_matches_finite_differences_of_position(arm):
    for q, _, _ in random_states(arm, 5, seed=6):
        J = arm.jacobian(q)
        for i, e in enumerate(tangent_basis(arm)):
            np.testing.assert_allclose(_fd(arm.ee_position, arm, q, e), J[:, i], atol=FD_TOL)


def test_jacobian_dot_v_matches_finite_differences_of_jacobian(arm):
    for q, v, _ in random_states(arm, 5, seed=7):
        expected = _fd(arm.jacobian, arm, q, v) @ v
        np.testing.assert_allclose(arm.jacobian_dot_v(q, v), expected, atol=1e-5)


def test_terms_equal_the_single_calls(arm):
    for q, v, _ in random_states(arm, 3, seed=8):
        T = arm.terms(q, v)
        np.testing.assert_allclose(T.M, arm.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(T.p, arm.ee_position(q), atol=1e-14)
        np.testing.assert_allclose(T.J, arm.jacobian(q), atol=1e-14)
        np.testing.assert_allclose(T.Jdot_v, arm.jacobian_dot_v(q, v), atol=1e-12)
        p, J = arm.kinematics(q)
        np.testing.assert_allclose(p, T.p, atol=1e-14)
        np.testing.assert_allclose(J, T.J, atol=1e-14)
        # the arrays of one call survive the next
        M_before = T.M.copy()
        arm.terms(*random_states(arm, 1, seed=9)[0][:2])
        np.testing.assert_array_equal(T.M, M_before)


def test_integrate_and_difference_match_pinocchio(arm):
    for q, v, _ in random_states(arm, 5, seed=10):
        q1 = arm.integrate(q, v, 0.01)
        np.testing.assert_allclose(q1, pin.integrate(arm.model, q, v * 0.01), atol=1e-14)
        np.testing.assert_allclose(arm.difference(q, q1), v * 0.01, atol=1e-12)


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
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.05 * arm.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), 1.05 * arm.gravity(q), rtol=1e-12, atol=1e-12)
