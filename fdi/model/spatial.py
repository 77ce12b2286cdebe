"""Spatial algebra and the recursive algorithms of rigid-body dynamics over the arrays of
``fdi.model.rigid_body``: placements, composite rigid bodies (M), recursive Newton-Euler (C v + g,
g, C^T v).

The conventions are Pinocchio's: a spatial vector is (linear, angular), expressed in its
joint's frame; a placement (R, p) maps the child frame's coordinates into the parent's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.jit import subkernel

__all__ = [
    "PRISMATIC",
    "REVOLUTE",
    "REVOLUTE_UNBOUNDED",
    "RigidBody",
    "RigidBodyWork",
    "Terms",
    "crba",
    "motion_inv",
    "placements",
    "rnea",
]

REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC = 0, 1, 2


class RigidBody(NamedTuple):
    """An arm as arrays, joint 0 being the universe. nj = njoints, nv = joint velocities."""

    parent: np.ndarray  # (nj,) int64
    jtype: np.ndarray  # (nj,) int64: REVOLUTE, REVOLUTE_UNBOUNDED or PRISMATIC
    axis: np.ndarray  # (nj, 3) unit joint axis in the joint frame
    place_R: np.ndarray  # (nj, 3, 3) joint placement in the parent joint's frame, at q = 0
    place_p: np.ndarray  # (nj, 3) [m]
    idx_q: np.ndarray  # (nj,) int64
    idx_v: np.ndarray  # (nj,) int64
    mass: np.ndarray  # (nj,) [kg]
    lever: np.ndarray  # (nj, 3) centre of mass in the joint frame [m]
    inertia: np.ndarray  # (nj, 3, 3) rotational inertia about the centre of mass [kg m^2]
    gravity: np.ndarray  # (3,) world frame [m/s^2]
    frame_joint: int  # the end-effector frame's parent joint
    frame_R: np.ndarray  # (3, 3) its placement in that joint's frame
    frame_p: np.ndarray  # (3,) [m]
    rows: np.ndarray  # (m,) int64: task rows of the 6-D (linear, angular) frame quantities
    damping: np.ndarray  # (nv,) viscous friction F [N m s/rad]


class RigidBodyWork(NamedTuple):
    """Scratch arrays of the kernels, allocated once per arm (``new_work``)."""

    oR: np.ndarray  # (nj, 3, 3) world placements
    op: np.ndarray  # (nj, 3)
    lR: np.ndarray  # (nj, 3, 3) placement in the parent frame at q
    lp: np.ndarray  # (nj, 3)
    vel: np.ndarray  # (nj, 6) spatial velocity in the joint frame
    acc: np.ndarray  # (nj, 6) spatial bias acceleration (zero joint acceleration, no gravity)
    force: np.ndarray  # (nj, 6) spatial force, with gravity
    mom: np.ndarray  # (nj, 6) subtree momentum
    gforce: np.ndarray  # (nj, 6) gravity force of the subtree
    c_mass: np.ndarray  # (nj,) composite inertias
    c_lever: np.ndarray  # (nj, 3)
    c_inertia: np.ndarray  # (nj, 3, 3)
    L: np.ndarray  # (nv, nv) Cholesky factor of M
    s6: np.ndarray  # (8, 6) 6-vector scratch
    s3: np.ndarray  # (4, 3) 3-vector scratch
    s33: np.ndarray  # (3, 3) 3x3 scratch
    fR1: np.ndarray  # (1, 3, 3) the frame placement as one-row arrays, for motion_inv
    fp1: np.ndarray  # (1, 3)


class Terms(NamedTuple):
    """Every model term of one control step at one state (q, v), computed once.

    Written by the compiled ``terms`` kernel, or by ``Robot.terms`` from Pinocchio: the same
    record either way, so every kernel reads both. The arrays belong to the caller.
    """

    M: np.ndarray  # (nv, nv)
    Minv: np.ndarray  # (nv, nv)
    nle: np.ndarray  # (nv,) C(q, v) v + g(q) [N m or N]
    g: np.ndarray  # (nv,) g(q)
    Ctv: np.ndarray  # (nv,) C(q, v)^T v, for a generalized-momentum observer
    friction: np.ndarray  # (nv,) viscous friction F v
    bias: np.ndarray  # (nv,) nle + F v: every velocity and gravity term of Eq. (1)
    p: np.ndarray  # (m,) task coordinates: position [m]; log3(R) entries for rotations [rad]
    J: np.ndarray  # (m, nv) task Jacobian, world-aligned
    Jdot_v: np.ndarray  # (m,) dJ/dt v [m/s^2]
    R: np.ndarray  # (3, 3) end-effector orientation in the world frame
    pos: np.ndarray  # (3,) end-effector position in the world frame [m]
    # (nj - 1 or 0, 6, nv): world-aligned Jacobian (linear, angular) of each joint's origin,
    # joint j in row j - 1; empty when nothing reads it (the contact diagnosis does)
    Jj: np.ndarray


# The kernels read each record member into a local once, index whole arrays with explicit
# row numbers, never take a view (``a[i]``) inside a loop, and pass helpers plain arrays.
# Every attribute read and every view costs a reference-count round trip, and those, not
# the arithmetic, dominated the first version (0.9 us for the placements of two joints).
@subkernel
def placements(rb: RigidBody, q: np.ndarray, w: RigidBodyWork) -> None:
    """Joint placements in the parent frame (lR, lp) and in the world (oR, op)."""
    axis, PR, Pp, jtype, idx_q, parent = (
        rb.axis,
        rb.place_R,
        rb.place_p,
        rb.jtype,
        rb.idx_q,
        rb.parent,
    )
    oR, op, lR, lp = w.oR, w.op, w.lR, w.lp
    for r in range(3):
        op[0, r] = 0.0
        for c in range(3):
            oR[0, r, c] = 1.0 if r == c else 0.0
    for i in range(1, parent.shape[0]):
        iq = idx_q[i]
        a0, a1, a2 = axis[i, 0], axis[i, 1], axis[i, 2]
        if jtype[i] == PRISMATIC:
            d = q[iq]
            for r in range(3):
                for c in range(3):
                    lR[i, r, c] = PR[i, r, c]
                lp[i, r] = Pp[i, r] + d * (PR[i, r, 0] * a0 + PR[i, r, 1] * a1 + PR[i, r, 2] * a2)
        else:
            if jtype[i] == REVOLUTE:
                c_, s_ = math.cos(q[iq]), math.sin(q[iq])
            else:
                c_, s_ = q[iq], q[iq + 1]
            # Rodrigues, written so that an axis along x, y or z gives exactly cos and sin
            C = 1.0 - c_
            j00 = c_ + C * a0 * a0
            j11 = c_ + C * a1 * a1
            j22 = c_ + C * a2 * a2
            j01 = C * a0 * a1 - s_ * a2
            j10 = C * a0 * a1 + s_ * a2
            j02 = C * a0 * a2 + s_ * a1
            j20 = C * a0 * a2 - s_ * a1
            j12 = C * a1 * a2 - s_ * a0
            j21 = C * a1 * a2 + s_ * a0
            for r in range(3):
                p0, p1, p2 = PR[i, r, 0], PR[i, r, 1], PR[i, r, 2]
                lR[i, r, 0] = p0 * j00 + p1 * j10 + p2 * j20
                lR[i, r, 1] = p0 * j01 + p1 * j11 + p2 * j21
                lR[i, r, 2] = p0 * j02 + p1 * j12 + p2 * j22
                lp[i, r] = Pp[i, r]
        par = parent[i]
        for r in range(3):
            acc = op[par, r]
            for k in range(3):
                acc += oR[par, r, k] * lp[i, k]
            op[i, r] = acc
            for c in range(3):
                acc = 0.0
                for k in range(3):
                    acc += oR[par, r, k] * lR[i, k, c]
                oR[i, r, c] = acc


@subkernel
def motion_inv(
    R: np.ndarray, p: np.ndarray, i: int, x: np.ndarray, xi: int, out: np.ndarray, oi: int
) -> None:
    """out[oi] = M^-1 x[xi] for the motion x[xi] (6,) and M = (R[i], p[i]):
    (R^T (x_lin - p x x_ang), R^T x_ang). out[oi] may not be x[xi]."""
    x0, x1, x2, x3, x4, x5 = x[xi, 0], x[xi, 1], x[xi, 2], x[xi, 3], x[xi, 4], x[xi, 5]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    lx = x0 - (p1 * x5 - p2 * x4)
    ly = x1 - (p2 * x3 - p0 * x5)
    lz = x2 - (p0 * x4 - p1 * x3)
    for r in range(3):
        out[oi, r] = R[i, 0, r] * lx + R[i, 1, r] * ly + R[i, 2, r] * lz
        out[oi, 3 + r] = R[i, 0, r] * x3 + R[i, 1, r] * x4 + R[i, 2, r] * x5


@subkernel
def _force_act_add(
    R: np.ndarray, p: np.ndarray, i: int, f: np.ndarray, fi: int, out: np.ndarray, oi: int
) -> None:
    """out[oi] += M f[fi] for the force f[fi] (6,), M = (R[i], p[i]):
    (R f_lin, R f_ang + p x R f_lin)."""
    f0, f1, f2, f3, f4, f5 = f[fi, 0], f[fi, 1], f[fi, 2], f[fi, 3], f[fi, 4], f[fi, 5]
    fx = R[i, 0, 0] * f0 + R[i, 0, 1] * f1 + R[i, 0, 2] * f2
    fy = R[i, 1, 0] * f0 + R[i, 1, 1] * f1 + R[i, 1, 2] * f2
    fz = R[i, 2, 0] * f0 + R[i, 2, 1] * f1 + R[i, 2, 2] * f2
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    out[oi, 0] += fx
    out[oi, 1] += fy
    out[oi, 2] += fz
    out[oi, 3] += R[i, 0, 0] * f3 + R[i, 0, 1] * f4 + R[i, 0, 2] * f5 + (p1 * fz - p2 * fy)
    out[oi, 4] += R[i, 1, 0] * f3 + R[i, 1, 1] * f4 + R[i, 1, 2] * f5 + (p2 * fx - p0 * fz)
    out[oi, 5] += R[i, 2, 0] * f3 + R[i, 2, 1] * f4 + R[i, 2, 2] * f5 + (p0 * fy - p1 * fx)


@subkernel
def _inertia_times(
    mass: np.ndarray,
    c: np.ndarray,
    inertia: np.ndarray,
    b: int,
    x: np.ndarray,
    xi: int,
    out: np.ndarray,
    oi: int,
) -> None:
    """out[oi] = Y_b x[xi]: the momentum (6,) of body b (mass, centre c, inertia I about c)
    moving at x[xi]: linear m (x_lin - c x x_ang), angular I x_ang + c x linear."""
    x0, x1, x2, x3, x4, x5 = x[xi, 0], x[xi, 1], x[xi, 2], x[xi, 3], x[xi, 4], x[xi, 5]
    m = mass[b]
    c0, c1, c2 = c[b, 0], c[b, 1], c[b, 2]
    lx = m * (x0 - (c1 * x5 - c2 * x4))
    ly = m * (x1 - (c2 * x3 - c0 * x5))
    lz = m * (x2 - (c0 * x4 - c1 * x3))
    out[oi, 0], out[oi, 1], out[oi, 2] = lx, ly, lz
    out[oi, 3] = (
        inertia[b, 0, 0] * x3 + inertia[b, 0, 1] * x4 + inertia[b, 0, 2] * x5 + (c1 * lz - c2 * ly)
    )
    out[oi, 4] = (
        inertia[b, 1, 0] * x3 + inertia[b, 1, 1] * x4 + inertia[b, 1, 2] * x5 + (c2 * lx - c0 * lz)
    )
    out[oi, 5] = (
        inertia[b, 2, 0] * x3 + inertia[b, 2, 1] * x4 + inertia[b, 2, 2] * x5 + (c0 * ly - c1 * lx)
    )


@subkernel
def _joint_motion(axis: np.ndarray, jtype: np.ndarray, i: int, out: np.ndarray, oi: int) -> None:
    """out[oi] = the joint's motion subspace S (6,) in its own frame."""
    a0, a1, a2 = axis[i, 0], axis[i, 1], axis[i, 2]
    if jtype[i] == PRISMATIC:
        out[oi, 0], out[oi, 1], out[oi, 2] = a0, a1, a2
        out[oi, 3], out[oi, 4], out[oi, 5] = 0.0, 0.0, 0.0
    else:
        out[oi, 0], out[oi, 1], out[oi, 2] = 0.0, 0.0, 0.0
        out[oi, 3], out[oi, 4], out[oi, 5] = a0, a1, a2


@subkernel
def _dot6(a: np.ndarray, ai: int, b: np.ndarray, bi: int) -> float:
    return (
        a[ai, 0] * b[bi, 0]
        + a[ai, 1] * b[bi, 1]
        + a[ai, 2] * b[bi, 2]
        + a[ai, 3] * b[bi, 3]
        + a[ai, 4] * b[bi, 4]
        + a[ai, 5] * b[bi, 5]
    )


@subkernel
def crba(rb: RigidBody, w: RigidBodyWork, M: np.ndarray) -> None:
    """M (nv, nv) by composite rigid bodies, from the placements in w."""
    parent, idx_v, axis, jtype = rb.parent, rb.idx_v, rb.axis, rb.jtype
    mass, lever, inertia = rb.mass, rb.lever, rb.inertia
    cm, cl, ci, s6, lR, lp, I2 = w.c_mass, w.c_lever, w.c_inertia, w.s6, w.lR, w.lp, w.s33
    nj = parent.shape[0]
    for i in range(nj):
        cm[i] = mass[i]
        for r in range(3):
            cl[i, r] = lever[i, r]
            for c in range(3):
                ci[i, r, c] = inertia[i, r, c]
    # s6 rows: 0 S, 1 F, 2 the transformed F
    for i in range(nj - 1, 0, -1):
        iv = idx_v[i]
        _joint_motion(axis, jtype, i, s6, 0)
        _inertia_times(cm, cl, ci, i, s6, 0, s6, 1)
        M[iv, iv] = _dot6(s6, 0, s6, 1)
        j = i
        while parent[j] > 0:
            for k in range(6):
                s6[2, k] = 0.0
            _force_act_add(lR, lp, j, s6, 1, s6, 2)
            for k in range(6):
                s6[1, k] = s6[2, k]
            j = parent[j]
            _joint_motion(axis, jtype, j, s6, 0)
            x = _dot6(s6, 0, s6, 1)
            jv = idx_v[j]
            M[jv, iv] = x
            M[iv, jv] = x
        par = parent[i]
        if par > 0:
            _add_inertia(cm, cl, ci, lR, lp, I2, par, i)


@subkernel
def _add_inertia(
    cm: np.ndarray,
    cl: np.ndarray,
    ci: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    I2: np.ndarray,
    dst: int,
    src: int,
) -> None:
    """Composite inertia dst += composite inertia src (mass cm, centre cl, inertia ci about
    it) moved by src's placement (R, p); I2 is (3, 3) scratch."""
    m2 = cm[src]
    if m2 == 0.0:
        return
    c20 = (
        p[src, 0]
        + R[src, 0, 0] * cl[src, 0]
        + R[src, 0, 1] * cl[src, 1]
        + R[src, 0, 2] * cl[src, 2]
    )
    c21 = (
        p[src, 1]
        + R[src, 1, 0] * cl[src, 0]
        + R[src, 1, 1] * cl[src, 1]
        + R[src, 1, 2] * cl[src, 2]
    )
    c22 = (
        p[src, 2]
        + R[src, 2, 0] * cl[src, 0]
        + R[src, 2, 1] * cl[src, 1]
        + R[src, 2, 2] * cl[src, 2]
    )
    # I2 = R I R^T
    for r in range(3):
        for c in range(3):
            I2[r, c] = (
                R[src, r, 0] * ci[src, 0, c]
                + R[src, r, 1] * ci[src, 1, c]
                + (R[src, r, 2] * ci[src, 2, c])
            )
    m1 = cm[dst]
    m = m1 + m2
    d0, d1, d2 = cl[dst, 0] - c20, cl[dst, 1] - c21, cl[dst, 2] - c22
    k = m1 * m2 / m
    dd = d0 * d0 + d1 * d1 + d2 * d2
    for r in range(3):
        dr = d0 if r == 0 else (d1 if r == 1 else d2)
        for c in range(3):
            dc = d0 if c == 0 else (d1 if c == 1 else d2)
            rir = I2[r, 0] * R[src, c, 0] + I2[r, 1] * R[src, c, 1] + I2[r, 2] * R[src, c, 2]
            ci[dst, r, c] += rir + k * ((dd if r == c else 0.0) - dr * dc)
    cl[dst, 0] = (m1 * cl[dst, 0] + m2 * c20) / m
    cl[dst, 1] = (m1 * cl[dst, 1] + m2 * c21) / m
    cl[dst, 2] = (m1 * cl[dst, 2] + m2 * c22) / m
    cm[dst] = m


@subkernel
def rnea(
    rb: RigidBody,
    w: RigidBodyWork,
    v: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    Ctv: np.ndarray,
    full: bool,
) -> None:
    """C v + g and, if ``full``, g and C^T v, at zero joint acceleration, from the
    placements in w.

    Leaves in w the joint velocities and bias accelerations (for J-dot v). C^T v is
    dT/dq: for joint i with motion subspace S_i, (v_i x S_i) . H_i, where H_i is the
    momentum of the subtree of joint i (derived in docs/engine.md).
    """
    parent, idx_v, axis, jtype = rb.parent, rb.idx_v, rb.axis, rb.jtype
    mass, lever, inertia, grav = rb.mass, rb.lever, rb.inertia, rb.gravity
    vel, acc, force, mom, gforce, s6 = w.vel, w.acc, w.force, w.mom, w.gforce, w.s6
    oR, lR, lp = w.oR, w.lR, w.lp
    nj = parent.shape[0]
    for k in range(6):
        vel[0, k] = 0.0
        acc[0, k] = 0.0
    # s6 rows: 0 S, 1 transported parent quantity, 2 gravity acceleration
    for i in range(1, nj):
        par = parent[i]
        qd = v[idx_v[i]]
        _joint_motion(axis, jtype, i, s6, 0)
        motion_inv(lR, lp, i, vel, par, vel, i)
        for k in range(6):
            vel[i, k] += s6[0, k] * qd
        motion_inv(lR, lp, i, acc, par, s6, 1)
        # a_i = transported a_parent + v_i x (S qd): (w x s_lin + v x s_ang, w x s_ang)
        v0, v1, v2, v3, v4, v5 = vel[i, 0], vel[i, 1], vel[i, 2], vel[i, 3], vel[i, 4], vel[i, 5]
        sl0, sl1, sl2 = s6[0, 0] * qd, s6[0, 1] * qd, s6[0, 2] * qd
        sa0, sa1, sa2 = s6[0, 3] * qd, s6[0, 4] * qd, s6[0, 5] * qd
        acc[i, 0] = s6[1, 0] + (v4 * sl2 - v5 * sl1) + (v1 * sa2 - v2 * sa1)
        acc[i, 1] = s6[1, 1] + (v5 * sl0 - v3 * sl2) + (v2 * sa0 - v0 * sa2)
        acc[i, 2] = s6[1, 2] + (v3 * sl1 - v4 * sl0) + (v0 * sa1 - v1 * sa0)
        acc[i, 3] = s6[1, 3] + (v4 * sa2 - v5 * sa1)
        acc[i, 4] = s6[1, 4] + (v5 * sa0 - v3 * sa2)
        acc[i, 5] = s6[1, 5] + (v3 * sa1 - v4 * sa0)
        # gravity as a base acceleration -g, seen in the joint frame: (-oR^T g, 0)
        for r in range(3):
            s6[2, r] = -(oR[i, 0, r] * grav[0] + oR[i, 1, r] * grav[1] + oR[i, 2, r] * grav[2])
            s6[2, 3 + r] = 0.0
        _inertia_times(mass, lever, inertia, i, s6, 2, gforce, i)
        _inertia_times(mass, lever, inertia, i, vel, i, mom, i)
        _inertia_times(mass, lever, inertia, i, acc, i, force, i)
        h0, h1, h2, h3, h4, h5 = mom[i, 0], mom[i, 1], mom[i, 2], mom[i, 3], mom[i, 4], mom[i, 5]
        # f = Y a + Y a_g + v x* (Y v): v x* h = (w x h_lin, w x h_ang + v x h_lin)
        force[i, 0] += gforce[i, 0] + (v4 * h2 - v5 * h1)
        force[i, 1] += gforce[i, 1] + (v5 * h0 - v3 * h2)
        force[i, 2] += gforce[i, 2] + (v3 * h1 - v4 * h0)
        force[i, 3] += gforce[i, 3] + (v4 * h5 - v5 * h4) + (v1 * h2 - v2 * h1)
        force[i, 4] += gforce[i, 4] + (v5 * h3 - v3 * h5) + (v2 * h0 - v0 * h2)
        force[i, 5] += gforce[i, 5] + (v3 * h4 - v4 * h3) + (v0 * h1 - v1 * h0)
    for i in range(nj - 1, 0, -1):
        iv = idx_v[i]
        _joint_motion(axis, jtype, i, s6, 0)
        nle[iv] = _dot6(s6, 0, force, i)
        par = parent[i]
        if par > 0:
            _force_act_add(lR, lp, i, force, i, force, par)
        if not full:
            continue
        g[iv] = _dot6(s6, 0, gforce, i)
        # (v x S) . H with v x S = (w x S_lin + v x S_ang, w x S_ang)
        v0, v1, v2, v3, v4, v5 = vel[i, 0], vel[i, 1], vel[i, 2], vel[i, 3], vel[i, 4], vel[i, 5]
        S0, S1, S2, S3, S4, S5 = s6[0, 0], s6[0, 1], s6[0, 2], s6[0, 3], s6[0, 4], s6[0, 5]
        Ctv[iv] = (
            (v4 * S2 - v5 * S1 + v1 * S5 - v2 * S4) * mom[i, 0]
            + (v5 * S0 - v3 * S2 + v2 * S3 - v0 * S5) * mom[i, 1]
            + (v3 * S1 - v4 * S0 + v0 * S4 - v1 * S3) * mom[i, 2]
            + (v4 * S5 - v5 * S4) * mom[i, 3]
            + (v5 * S3 - v3 * S5) * mom[i, 4]
            + (v3 * S4 - v4 * S3) * mom[i, 5]
        )
        if par > 0:
            _force_act_add(lR, lp, i, gforce, i, gforce, par)
            _force_act_add(lR, lp, i, mom, i, mom, par)
