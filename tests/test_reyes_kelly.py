"""The shipped URDF reproduces the paper's closed-form model (Section 5.1) through Pinocchio.

Two comparisons: against the closed form with coefficients computed from the physical
parameters (exact to rounding, 1e-10), and against the paper's printed 3-decimal
coefficients, with a tolerance equal to the printed rounding of each coefficient times the
size of the term it multiplies.
"""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import assert_close, random_states

G0 = 9.81
L1 = L2 = 0.45
LC1, LC2 = 0.091, 0.048
M1, M2 = 23.902, 3.880
I1, I2 = 1.266, 0.093

EXACT = {
    "a1": M1 * LC1**2 + M2 * (L1**2 + LC2**2) + I1 + I2,  # M11 without the cos q2 term
    "a2": M2 * L1 * LC2,  # coefficient of cos q2 and sin q2
    "a3": M2 * LC2**2 + I2,  # M22
    "g1": (M1 * LC1 + M2 * L1) * G0,
    "g2": M2 * LC2 * G0,
}
PAPER = {"a1": 2.351, "a2": 0.084, "a3": 0.102, "g1": 38.465, "g2": 1.825}
F = np.array([2.288, 0.175])


def closed_form(q, v, c):
    q1, q2 = q
    dq1, dq2 = v
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    M = np.array(
        [[c["a1"] + 2 * c["a2"] * c2, c["a3"] + c["a2"] * c2], [c["a3"] + c["a2"] * c2, c["a3"]]]
    )
    Cv = np.array([-2 * c["a2"] * s2 * dq1 * dq2 - c["a2"] * s2 * dq2**2, c["a2"] * s2 * dq1**2])
    g = np.array([c["g1"] * s1 + c["g2"] * s12, c["g2"] * s12])
    p = L1 * np.array([s1 + s12, -(c1 + c12)])
    J = L1 * np.array([[c1 + c12, c12], [s1 + s12, s12]])
    # d/dt J applied to v
    Jdv = L1 * np.array(
        [-s1 * dq1**2 - s12 * (dq1 + dq2) ** 2, c1 * dq1**2 + c12 * (dq1 + dq2) ** 2]
    )
    return M, Cv, g, p, J, Jdv


def test_physical_parameters_give_the_papers_coefficients():
    # the reference notes: 2.3516, 0.0838, 0.1019, 38.466, 1.827 against the printed values
    for key, printed in PAPER.items():
        assert EXACT[key] == pytest.approx(printed, abs=2.5e-3), key


@pytest.mark.parametrize("seed", [0, 1])
def test_dynamics_match_closed_form_exactly(reyes_kelly, seed):
    for q, v, _ in random_states(reyes_kelly, 25, seed):
        M, Cv, g, p, J, Jdv = closed_form(q, v, EXACT)
        assert_close(reyes_kelly.mass_matrix(q), M, rtol=0, atol=1e-10)
        C = reyes_kelly.coriolis_matrix(q, v)
        assert_close(C @ v, Cv, rtol=0, atol=1e-10)
        assert_close(reyes_kelly.gravity(q), g, rtol=0, atol=1e-10)
        assert_close(reyes_kelly.viscous_friction(v), F * v, rtol=0, atol=1e-14)
        assert_close(reyes_kelly.ee_position(q), p, rtol=0, atol=1e-12)
        assert_close(reyes_kelly.jacobian(q), J, rtol=0, atol=1e-12)
        assert_close(reyes_kelly.jacobian_dot_v(q, v), Jdv, rtol=0, atol=1e-10)


def test_dynamics_match_papers_printed_coefficients(reyes_kelly):
    d = {k: abs(EXACT[k] - PAPER[k]) for k in PAPER}  # the printed rounding of each term
    for q, v, _ in random_states(reyes_kelly, 50, seed=2):
        M, Cv, g, *_ = closed_form(q, v, PAPER)
        c2, s2 = abs(np.cos(q[1])), abs(np.sin(q[1]))
        tol_M = np.array(
            [
                [d["a1"] + 2 * d["a2"] * c2, d["a3"] + d["a2"] * c2],
                [d["a3"] + d["a2"] * c2, d["a3"]],
            ]
        )
        tol_Cv = d["a2"] * s2 * np.array([2 * abs(v[0] * v[1]) + v[1] ** 2, v[0] ** 2])
        tol_g = np.array([d["g1"] + d["g2"], d["g2"]])
        assert np.all(np.abs(reyes_kelly.mass_matrix(q) - M) <= tol_M + 1e-12)
        Cv_pin = reyes_kelly.coriolis_matrix(q, v) @ v
        assert np.all(np.abs(Cv_pin - Cv) <= tol_Cv + 1e-12)
        assert np.all(np.abs(reyes_kelly.gravity(q) - g) <= tol_g + 1e-12)
    # the largest gap is g2, 1.8270 against the printed 1.825 (0.11 %): more than 3-decimal
    # rounding; the reference notes record it. g1 is next (8.1e-4), the M terms within 6e-4.
    assert max(d.values()) == pytest.approx(d["g2"]) and d["g2"] < 2.1e-3
    assert d["g1"] < 8.2e-4 and max(d["a1"], d["a2"], d["a3"]) < 6e-4


def test_hanging_down_is_the_singular_rest_position(reyes_kelly):
    q = np.zeros(2)
    assert_close(reyes_kelly.ee_position(q), [0.0, -0.9], rtol=0.0, atol=1e-12)
    assert_close(reyes_kelly.gravity(q), 0.0, rtol=0.0, atol=1e-12)
    assert np.linalg.matrix_rank(reyes_kelly.jacobian(q), tol=1e-9) == 1
    # a quarter turn of joint 1 lifts the arm to horizontal: gravity torque is maximal
    g = reyes_kelly.gravity(np.array([np.pi / 2, 0.0]))
    assert_close(g, [EXACT["g1"] + EXACT["g2"], EXACT["g2"]], rtol=0.0, atol=1e-10)


def test_viscous_friction_comes_from_urdf_damping(reyes_kelly):
    np.testing.assert_array_equal(reyes_kelly.damping, F)
