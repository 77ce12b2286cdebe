"""The small dense linear algebra of the kernels against numpy and Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fdi.core.linalg import cho_inverse, cho_solve, cholesky, exp3, log3, matmul, solve, sym_eig_min

from .conftest import assert_close


@pytest.mark.parametrize("n", [1, 2, 3, 6, 7])
def test_cholesky_solve_inverse_and_eigenvalue(n):
    rng = np.random.default_rng(20 + n)
    for _ in range(20):
        A = rng.normal(size=(n, n))
        A = A @ A.T + 0.1 * np.eye(n)
        L = np.zeros((n, n))
        assert cholesky(A, L)
        assert_close(L, np.linalg.cholesky(A), rtol=0, atol=1e-13 * np.abs(A).max())
        b = rng.normal(size=n)
        x = np.zeros(n)
        cho_solve(L, b, x)
        assert_close(A @ x, b, rtol=0.0, atol=1e-12 * np.abs(b).max() * np.linalg.cond(A))
        inv = np.zeros((n, n))
        cho_inverse(L, inv)
        assert_close(inv @ A, np.eye(n), rtol=0.0, atol=1e-12 * np.linalg.cond(A))
        np.testing.assert_array_equal(inv, inv.T)
        B = rng.normal(size=(n, n))
        y, work = np.zeros(n), np.zeros((n, n + 1))
        assert solve(B, b, y, work)
        assert_close(B @ y, b, rtol=0.0, atol=1e-11 * np.linalg.cond(B))
        lo = sym_eig_min(A, np.zeros((n, n)))
        assert lo == pytest.approx(np.linalg.eigvalsh(A).min(), rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("shape", [(1, 1, 1), (3, 7, 7), (2, 3, 6), (7, 6, 3)])
def test_matmul_is_the_matrix_product(shape):
    r, k, c = shape
    rng = np.random.default_rng(sum(shape))
    A, B = rng.normal(size=(r, k)), rng.normal(size=(k, c))
    out = np.full((r, c), np.nan)
    matmul(A, B, out)
    assert_close(out, A @ B, rtol=0, atol=1e-14 * k)


def test_cholesky_refuses_what_is_not_positive_definite():
    L = np.zeros((2, 2))
    assert not cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]), L)
    assert not cholesky(np.array([[np.nan, 0.0], [0.0, 1.0]]), L)
    assert not solve(np.zeros((2, 2)), np.ones(2), np.zeros(2), np.zeros((2, 3)))


@pytest.mark.parametrize(
    "theta", [0.0, 1e-9, 1e-5, 1e-3, 0.5, 2.0, 3.0, 3.1, np.pi - 1e-4, np.pi - 1e-8]
)
def test_exp3_and_log3_agree_with_pinocchio_at_every_angle(theta):
    rng = np.random.default_rng(30)
    for _ in range(50):
        axis = rng.normal(size=3)
        w = theta * axis / np.linalg.norm(axis)
        R = np.zeros((3, 3))
        exp3(w, R)
        assert_close(R, pin.exp3(w), rtol=0, atol=2e-15)
        back = np.zeros(3)
        log3(pin.exp3(w), back)
        assert_close(back, w, rtol=0, atol=4e-15)
