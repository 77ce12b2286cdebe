"""Small dense linear algebra for the compiled kernels, in explicit loops.

Inside numba each BLAS or LAPACK call on a 2x2 to 7x7 matrix costs 0.2 to 4 us, more than
the arithmetic itself, so the kernels use these loops instead. Every routine writes into
arrays the caller owns and allocates nothing. ``tests/test_linalg.py`` checks each one
against numpy and Pinocchio.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel, subkernel

__all__ = [
    "cho_inverse",
    "cho_solve",
    "cholesky",
    "exp3",
    "log3",
    "matmul",
    "norm2",
    "solve",
    "sym_eig_min",
]


@kernel
def cholesky(A: np.ndarray, L: np.ndarray) -> bool:
    """L L^T = A for symmetric positive-definite A (n, n); False if A is not."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # also catches NaN
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@kernel
def cho_solve(L: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """x = A^-1 b from the Cholesky factor L of A; x may be b."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@kernel
def cho_inverse(L: np.ndarray, Ainv: np.ndarray) -> None:
    """A^-1 (n, n), symmetric, from the Cholesky factor L of A."""
    n = L.shape[0]
    # W = L^-1, lower triangular, in Ainv's lower triangle first
    for j in range(n):
        Ainv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Ainv[k, j]
            Ainv[i, j] = s / L[i, i]
    # A^-1 = W^T W, computed column by column from the bottom so W is read before overwritten
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s += Ainv[k, i] * Ainv[k, j]
            Ainv[j, i] = s  # j >= i: the lower triangle of W below row j is still intact
    for i in range(n):
        for j in range(i + 1, n):
            Ainv[i, j] = Ainv[j, i]


@subkernel
def norm2(x: np.ndarray) -> float:
    """The Euclidean norm of a vector."""
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * x[i]
    return math.sqrt(s)


@kernel
def matmul(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """out (r, c) = A (r, k) B (k, c); out may not be A or B."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@kernel
def solve(A: np.ndarray, b: np.ndarray, x: np.ndarray, work: np.ndarray) -> bool:
    """x = A^-1 b by Gaussian elimination with partial pivoting; work is (n, n + 1).

    False if A is singular to working precision. A and b are not modified.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            work[i, j] = A[i, j]
        work[i, n] = b[i]
    for c in range(n):
        p = c
        big = abs(work[c, c])
        for r in range(c + 1, n):
            if abs(work[r, c]) > big:
                big = abs(work[r, c])
                p = r
        if not big > 0.0:
            return False
        if p != c:
            for j in range(c, n + 1):
                tmp = work[c, j]
                work[c, j] = work[p, j]
                work[p, j] = tmp
        for r in range(c + 1, n):
            f = work[r, c] / work[c, c]
            if f != 0.0:
                for j in range(c, n + 1):
                    work[r, j] -= f * work[c, j]
    for i in range(n - 1, -1, -1):
        s = work[i, n]
        for j in range(i + 1, n):
            s -= work[i, j] * x[j]
        x[i] = s / work[i, i]
    return True


@kernel
def sym_eig_min(S: np.ndarray, work: np.ndarray) -> float:
    """The smallest eigenvalue of the symmetric matrix S (n, n), by cyclic Jacobi sweeps.

    work is (n, n); S is not modified. Accurate to rounding for the small matrices here.
    """
    n = S.shape[0]
    for i in range(n):
        for j in range(n):
            work[i, j] = S[i, j]
    for _sweep in range(50):
        off = 0.0
        diag = 0.0
        for i in range(n):
            diag += work[i, i] * work[i, i]
            for j in range(i + 1, n):
                off += work[i, j] * work[i, j]
        if off <= 1e-30 * diag or off == 0.0:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = work[p, q]
                if apq == 0.0:
                    continue
                theta = (work[q, q] - work[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp = work[k, p]
                    akq = work[k, q]
                    work[k, p] = c * akp - s * akq
                    work[k, q] = s * akp + c * akq
                for k in range(n):
                    apk = work[p, k]
                    aqk = work[q, k]
                    work[p, k] = c * apk - s * aqk
                    work[q, k] = s * apk + c * aqk
    lo = work[0, 0]
    for i in range(1, n):
        if work[i, i] < lo:
            lo = work[i, i]
    return lo


@kernel
def log3(R: np.ndarray, w: np.ndarray) -> None:
    """w = log(R) (3,), the rotation vector of the rotation matrix R (3, 3) [rad]."""
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    sn = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)  # sin(theta) >= 0
    # atan2, not acos: acos loses half the digits near theta = 0 and theta = pi
    theta = math.atan2(sn, c)
    if theta < 1e-4:
        k = 0.5 + theta * theta / 12.0  # theta / (2 sin theta), to O(theta^4)
        w[0], w[1], w[2] = k * vx, k * vy, k * vz
        return
    if theta < 3.0:
        k = theta / (2.0 * sn)
        w[0], w[1], w[2] = k * vx, k * vy, k * vz
        return
    # near pi the skew part vanishes and the axis comes from the symmetric part:
    # (R + R^T) / 2 - c I = (1 - c) a a^T. Its column with the largest diagonal gives a
    # to full precision; the skew part, 2 sin(theta) a, gives the sign.
    k = 0
    if R[1, 1] > R[k, k]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    s = 1.0 - c
    ax = (0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)) / s
    ay = (0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)) / s
    az = (0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)) / s
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    if ax * vx + ay * vy + az * vz < 0.0:
        norm = -norm
    w[0], w[1], w[2] = theta * ax / norm, theta * ay / norm, theta * az / norm


@kernel
def exp3(w: np.ndarray, R: np.ndarray) -> None:
    """R = exp([w]x) (3, 3), the rotation of the rotation vector w (3,) [rad] (Rodrigues)."""
    theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    theta = math.sqrt(theta2)
    if theta < 1e-4:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    x, y, z = w[0], w[1], w[2]
    R[0, 0] = 1.0 - b * (y * y + z * z)
    R[1, 1] = 1.0 - b * (x * x + z * z)
    R[2, 2] = 1.0 - b * (x * x + y * y)
    R[0, 1] = b * x * y - a * z
    R[1, 0] = b * x * y + a * z
    R[0, 2] = b * x * z + a * y
    R[2, 0] = b * x * z - a * y
    R[1, 2] = b * y * z - a * x
    R[2, 1] = b * y * z + a * x
