"""Sensor fault or contact: which hypotheses explain the momentum observer's residual.

The residual r (n,) that crossed its bound b is scaled joint by joint to x_i = r_i /
((1 + margin) b_i), so that the declared uncertainty alone keeps every |x_i| < 1. A
hypothesis is a set of columns A that the residual would lie in, up to that uncertainty,
were it true. Then x = A c + u with |u_l| < 1, and the part of x off the span of A is
(I - P_A) u, P_A the orthogonal projection on the span (scaled the same way), whose
component i is at most sum_l |(I - P_A)_il|. The hypothesis is consistent when every
component of (I - P_A) x is within that worst case (``misfit`` <= 1): it always is for the
true one, whatever the uncertainty does within its bound:

- a wrist-force error (a sensor bias): A = J^T, (n, m);
- a contact on the link of joint j: A = J_j^T, (n, 6), the joint's 6-D Jacobian (any force
  at any point of the link is a force and a moment at the joint's origin); its torques
  vanish on the joints beyond j.

A link is told apart from the sensor only if the wrist's span is not inside its own (some
wrist direction keeps DISTINCT of its length outside): the links next to the wrist
usually are not, and a contact there reads as a sensor fault (docs/contact.md measures it).

Decision: the sensor consistent and no distinguishable link consistent: ``sensor_fault``;
the sensor rejected and a link consistent: ``contact`` on the innermost consistent link
(the contact is at least that far out); both consistent: ``ambiguous``; nothing
consistent (two causes at once): ``contact`` on the best-fitting link, never accommodated.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.jit import kernel
from ..core.linalg import norm2

__all__ = [
    "AMBIGUOUS",
    "CONTACT",
    "DISTINCT",
    "NONE",
    "SENSOR_FAULT",
    "DiscriminationWork",
    "discriminate",
    "new_discrimination_work",
    "span_residual",
]

NONE, SENSOR_FAULT, CONTACT, AMBIGUOUS = 0, 1, 2, 3
DISTINCT = 0.2  # a wrist direction this far (of its length) outside a link's span


class DiscriminationWork(NamedTuple):
    """Scratch for the tests (n joints, m task axes)."""

    x: np.ndarray  # (n,) the scaled residual
    D: np.ndarray  # (n,) the scaling, 1 / ((1 + margin) b)
    A: np.ndarray  # (n, 6) a hypothesis' columns, scaled
    Q: np.ndarray  # (n, 6) their orthonormal basis
    Qw: np.ndarray  # (n, m) the wrist's
    r: np.ndarray  # (n,)
    u: np.ndarray  # (n,)


def new_discrimination_work(n: int, m: int) -> DiscriminationWork:
    z = np.zeros
    return DiscriminationWork(z(n), z(n), z((n, 6)), z((n, 6)), z((n, m)), z(n), z(n))


@kernel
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


@kernel
def discriminate(
    W: DiscriminationWork,
    residual: np.ndarray,
    bound: np.ndarray,
    margin: float,
    J: np.ndarray,
    Jj: np.ndarray,
    links: np.ndarray,
) -> tuple[int, int]:
    """(diagnosis code, the contact's joint or -1) for a residual (n,) over its bound (n,);
    J (m, n) the wrist's Jacobian, Jj (nj - 1, 6, n) the joints', links (L,) the joints
    whose links a contact may touch."""
    n, m = residual.shape[0], J.shape[0]
    x, D, A, Q, Qw, r, u = W.x, W.D, W.A, W.Q, W.Qw, W.r, W.u
    for i in range(n):  # the scaling D, once: every hypothesis is scaled the same way
        s = (1.0 + margin) * bound[i]
        D[i] = 1.0 / s if s > 0.0 else 0.0
        x[i] = residual[i] * D[i]
    # the sensor: A = D J^T; keep its orthonormal basis in Qw
    for i in range(n):
        for a in range(m):
            A[i, a] = J[a, i] * D[i]
    kw = span_residual(A, m, x, Q, r)
    sensor_ok = misfit(Q, kw, r) <= 1.0
    for i in range(n):
        for a in range(m):
            Qw[i, a] = Q[i, a] if a < kw else 0.0
    innermost, best, best_res = -1, -1, math.inf
    distinct_ok = False
    for li in range(links.shape[0]):
        j = links[li]
        for i in range(n):
            for c in range(6):
                A[i, c] = Jj[j - 1, c, i] * D[i]
        kj = span_residual(A, 6, x, Q, r)
        res = misfit(Q, kj, r)
        if res < best_res:
            best, best_res = j, res
        if res > 1.0:
            continue
        if innermost < 0:
            innermost = j
        # is the wrist's span inside this link's? project each wrist direction on it
        outside = 0.0
        for a in range(kw):
            for i in range(n):
                u[i] = Qw[i, a]
            for b in range(kj):
                s = 0.0
                for i in range(n):
                    s += Q[i, b] * Qw[i, a]
                for i in range(n):
                    u[i] -= s * Q[i, b]
            outside = max(outside, norm2(u))
        if outside > DISTINCT:
            distinct_ok = True
    if sensor_ok and not distinct_ok:
        return SENSOR_FAULT, -1
    if sensor_ok:
        return AMBIGUOUS, -1
    if innermost >= 0:
        return CONTACT, innermost
    return CONTACT, best
