"""Sensor fault or contact: which hypotheses explain the momentum observer's residual.

The residual r (n,) is scaled joint by joint to x_i = r_i / ((1 + margin) b_i), b its
bound, so that the declared uncertainty alone keeps every |x_i| < 1. A hypothesis is a
set of columns A that the residual would lie in, up to that uncertainty, were it true.
Then x = A c + u with |u_l| < 1, and the part of x off the span of A is (I - P_A) u, P_A
the orthogonal projection on the span (scaled the same way), whose component i is at most
sum_l |(I - P_A)_il| when every |u_l| <= 1. The hypothesis is consistent when every
component of (I - P_A) x is within that worst case (``misfit`` <= 1). The test holds for
the true hypothesis as long as the residual's uncertainty stays within its bound
component by component; it is a worst case for that bound, not a probability.

- a wrist-force error (a sensor bias): A = J^T, (n, m);
- a contact on the link of joint j: A = J_j^T, (n, 6), the joint's 6-D Jacobian at its
  origin (any force at any point of the link is a force and a moment there); its torques
  vanish on the joints beyond j. The candidates include the sensor's own link: a push on
  it between its joint and the sensor is not measured by the sensor. That link's span
  contains the wrist's, so a residual the sensor explains is always one this link
  explains too: a sensor fault can never be told apart from the joint torques alone, and
  the momentum observer declares one only on positive evidence from the reading itself
  (``fdi.observers.momentum_kernel``).

``hypotheses`` runs every test once per sample and leaves each link's misfit in the work
arrays; the momentum observer's step decides from them, the evidence and the episode.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.jit import kernel, subkernel

__all__ = [
    "AMBIGUOUS",
    "CONTACT",
    "NONE",
    "SENSOR_FAULT",
    "DiscriminationWork",
    "hypotheses",
    "new_discrimination_work",
    "span_residual",
]

NONE, SENSOR_FAULT, CONTACT, AMBIGUOUS = 0, 1, 2, 3


class DiscriminationWork(NamedTuple):
    """Scratch and results of the tests (n joints, m task axes, L candidate links)."""

    x: np.ndarray  # (n,) the scaled residual
    D: np.ndarray  # (n,) the scaling, 1 / ((1 + margin) b)
    A: np.ndarray  # (n, 6) a hypothesis' columns, scaled
    Q: np.ndarray  # (n, 6) their orthonormal basis
    r: np.ndarray  # (n,)
    misfit: np.ndarray  # (L,) each candidate link's misfit at the last test


def new_discrimination_work(n: int, m: int, links: int) -> DiscriminationWork:
    z = np.zeros
    width = max(6, m)
    return DiscriminationWork(z(n), z(n), z((n, width)), z((n, width)), z(n), z(links))


@subkernel
def span_residual(A: np.ndarray, c: int, x: np.ndarray, Q: np.ndarray, r: np.ndarray) -> int:
    """Orthonormalise the first c columns of A into Q (modified Gram-Schmidt, twice, columns
    dependent to 1e-9 of their length dropped), and r = x - Q Q^T x. Returns the rank."""
    n = x.shape[0]
    k = 0
    for col in range(c):
        norm0 = 0.0
        for i in range(n):
            Q[i, k] = A[i, col]
            norm0 += A[i, col] * A[i, col]
        if norm0 == 0.0:
            continue
        for _ in range(2):
            for b in range(k):
                s = 0.0
                for i in range(n):
                    s += Q[i, b] * Q[i, k]
                for i in range(n):
                    Q[i, k] -= s * Q[i, b]
        norm = 0.0
        for i in range(n):
            norm += Q[i, k] * Q[i, k]
        if norm <= 1e-18 * norm0:
            continue
        inv = 1.0 / math.sqrt(norm)
        for i in range(n):
            Q[i, k] *= inv
        k += 1
    for i in range(n):
        r[i] = x[i]
    for b in range(k):
        s = 0.0
        for i in range(n):
            s += Q[i, b] * x[i]
        for i in range(n):
            r[i] -= s * Q[i, b]
    return k


@kernel
def misfit(Q: np.ndarray, k: int, r: np.ndarray) -> float:
    """max_i |r_i| / sum_l |(I - Q Q^T)_il| over the first k columns of Q: at most 1 for any
    r = (I - Q Q^T) u with every |u_l| <= 1 (the worst case of each component, exactly)."""
    n = r.shape[0]
    worst = 0.0
    for i in range(n):
        row = 0.0
        for col in range(n):
            s = 1.0 if i == col else 0.0
            for b in range(k):
                s -= Q[i, b] * Q[col, b]
            row += abs(s)
        if row > 1e-12:
            worst = max(worst, abs(r[i]) / row)
        elif abs(r[i]) > 1e-9:
            worst = math.inf
    return worst


@subkernel
def hypotheses(
    W: DiscriminationWork,
    residual: np.ndarray,
    bound: np.ndarray,
    margin: float,
    J: np.ndarray,
    Jj: np.ndarray,
    links: np.ndarray,
) -> bool:
    """Test the residual (n,) against its bound (n,): whether the wrist's hypothesis is
    consistent (returned), each candidate link's misfit in W.misfit, the scaled residual
    in W.x. J (m, n) the wrist's Jacobian, Jj (nj - 1, 6, n) the joints', links (L,) the
    candidate joints."""
    n, m = residual.shape[0], J.shape[0]
    x, D, A, Q, r = W.x, W.D, W.A, W.Q, W.r
    for i in range(n):  # the scaling D, once: every hypothesis is scaled the same way
        s = (1.0 + margin) * bound[i]
        D[i] = 1.0 / s if s > 0.0 else 0.0
        x[i] = residual[i] * D[i]
    for i in range(n):
        for a in range(m):
            A[i, a] = J[a, i] * D[i]
    sensor = misfit(Q, span_residual(A, m, x, Q, r), r) <= 1.0
    for li in range(links.shape[0]):
        j = links[li]
        for i in range(n):
            for c in range(6):
                A[i, c] = Jj[j - 1, c, i] * D[i]
        W.misfit[li] = misfit(Q, span_residual(A, 6, x, Q, r), r)
    return sensor
