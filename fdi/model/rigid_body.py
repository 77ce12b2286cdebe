"""The rigid-body terms of an arm, compiled, with Pinocchio as the source of the model.

(The recursive algorithms themselves are in ``fdi.model.spatial``.)

Pinocchio parses the URDF, locks joints, applies gravity, mass scale and frames; ``export``
reads the resulting model into plain arrays (joint placements, axes, inertias, the
end-effector frame), and the kernels below compute from them what the control loop needs:
placements, M (composite rigid bodies), C v + g and g (recursive Newton-Euler), C^T v, the
world-aligned frame Jacobian J and J-dot v, M^-1 and forward dynamics (Cholesky). The
algorithms and conventions are Pinocchio's (spatial vectors as (linear, angular) in each
joint's frame), and ``tests/test_rigid_body.py`` checks every term against Pinocchio at
random states of every shipped arm.

Supported joints: revolute (any axis), continuous (revolute unbounded, stored as cos/sin)
and prismatic (any axis). ``unsupported_joints`` names any other joint, and the caller
falls back to Pinocchio itself.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..core.jit import kernel, subkernel
from ..core.linalg import cho_inverse, cho_solve, cholesky, log3
from .spatial import (
    PRISMATIC,
    REVOLUTE,
    REVOLUTE_UNBOUNDED,
    RigidBody,
    RigidBodyWork,
    Terms,
    crba,
    motion_inv,
    placements,
    rnea,
)

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


__all__ = [
    "RigidBody",
    "RigidBodyWork",
    "Terms",
    "difference",
    "export",
    "forward_dynamics",
    "integrate",
    "joint_jacobians",
    "kinematics",
    "new_terms",
    "new_work",
    "point_force_torque",
    "terms",
    "unsupported_joints",
]


def unsupported_joints(model: pin.Model) -> list[str]:
    """The joints of ``model`` that the compiled kernels do not handle, by name and type."""
    out = []
    for i, j in enumerate(model.joints[1:], start=1):
        if _joint_type(j) is None:
            out.append(f"{model.names[i]} ({j.shortname()})")
    return out


def _joint_type(j: pin.JointModel) -> tuple[int, tuple[float, float, float]] | None:
    name = j.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return REVOLUTE, _AXES[name[-1]]
    if name in ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ"):
        return REVOLUTE_UNBOUNDED, _AXES[name[-1]]
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return PRISMATIC, _AXES[name[-1]]
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        a = j.extract().axis
        return REVOLUTE if "Revolute" in name else PRISMATIC, (
            float(a[0]),
            float(a[1]),
            float(a[2]),
        )
    return None


def export(
    model: pin.Model, frame_id: int, rows: tuple[int, ...], damping: np.ndarray
) -> RigidBody:
    """The arrays of ``model`` (already locked, with gravity and mass scale applied).

    Raises ValueError for joints the kernels do not handle (see ``unsupported_joints``).
    """
    bad = unsupported_joints(model)
    if bad:
        raise ValueError("joints the compiled kernels do not handle: " + ", ".join(bad))
    nj = model.njoints
    jtype = np.zeros(nj, dtype=np.int64)
    axis = np.zeros((nj, 3))
    place_R = np.zeros((nj, 3, 3))
    place_p = np.zeros((nj, 3))
    mass = np.zeros(nj)
    lever = np.zeros((nj, 3))
    inertia = np.zeros((nj, 3, 3))
    idx_q = np.zeros(nj, dtype=np.int64)
    idx_v = np.zeros(nj, dtype=np.int64)
    place_R[0] = np.eye(3)
    for i in range(1, nj):
        joint = _joint_type(model.joints[i])
        if joint is None:  # unsupported_joints above refused it
            raise ValueError(f"joint {model.names[i]!r} is not handled by the kernels")
        kind, ax = joint
        jtype[i] = kind
        axis[i] = ax
        placement = model.jointPlacements[i]
        place_R[i] = placement.rotation
        place_p[i] = placement.translation
        body = model.inertias[i]
        mass[i] = body.mass
        lever[i] = body.lever
        inertia[i] = body.inertia
        idx_q[i] = model.joints[i].idx_q
        idx_v[i] = model.joints[i].idx_v
    frame = model.frames[frame_id]
    return RigidBody(
        parent=np.array(model.parents, dtype=np.int64),
        jtype=jtype,
        axis=axis,
        place_R=place_R,
        place_p=place_p,
        idx_q=idx_q,
        idx_v=idx_v,
        mass=mass,
        lever=lever,
        inertia=inertia,
        gravity=np.array(model.gravity.linear, dtype=float),
        frame_joint=int(frame.parentJoint),
        # copies: eigenpy hands out views of the model's memory, which adding a frame to
        # the model reallocates (a view would then read freed memory)
        frame_R=np.array(frame.placement.rotation, dtype=float, copy=True),
        frame_p=np.array(frame.placement.translation, dtype=float, copy=True),
        rows=np.array(rows, dtype=np.int64),
        damping=np.array(damping, dtype=float),
    )


def new_work(rb: RigidBody) -> RigidBodyWork:
    nj, nv = rb.parent.shape[0], rb.damping.shape[0]
    return RigidBodyWork(
        oR=np.zeros((nj, 3, 3)),
        op=np.zeros((nj, 3)),
        lR=np.zeros((nj, 3, 3)),
        lp=np.zeros((nj, 3)),
        vel=np.zeros((nj, 6)),
        acc=np.zeros((nj, 6)),
        force=np.zeros((nj, 6)),
        mom=np.zeros((nj, 6)),
        gforce=np.zeros((nj, 6)),
        c_mass=np.zeros(nj),
        c_lever=np.zeros((nj, 3)),
        c_inertia=np.zeros((nj, 3, 3)),
        L=np.zeros((nv, nv)),
        s6=np.zeros((8, 6)),
        s3=np.zeros((4, 3)),
        s33=np.zeros((3, 3)),
        fR1=np.ascontiguousarray(rb.frame_R).reshape(1, 3, 3).copy(),
        fp1=np.ascontiguousarray(rb.frame_p).reshape(1, 3).copy(),
    )


def new_terms(nv: int, m: int, joints: int = 0) -> Terms:
    """Terms for an arm of nv velocities and m task axes; joints: the rows of Jj (nj - 1
    when the joint Jacobians are wanted, else 0)."""
    return Terms(
        M=np.zeros((nv, nv)),
        Minv=np.zeros((nv, nv)),
        nle=np.zeros(nv),
        g=np.zeros(nv),
        Ctv=np.zeros(nv),
        friction=np.zeros(nv),
        bias=np.zeros(nv),
        p=np.zeros(m),
        J=np.zeros((m, nv)),
        Jdot_v=np.zeros(m),
        R=np.zeros((3, 3)),
        pos=np.zeros(3),
        Jj=np.zeros((joints, 6, nv)),
    )


# -- configuration space ----------------------------------------------------------------------
@kernel
def integrate(rb: RigidBody, q: np.ndarray, v: np.ndarray, dt: float, out: np.ndarray) -> None:
    """out = q (+) v dt on the joint manifold (pin.integrate); out may be q."""
    for i in range(1, rb.parent.shape[0]):
        iq, iv = rb.idx_q[i], rb.idx_v[i]
        if rb.jtype[i] == REVOLUTE_UNBOUNDED:
            c0, s0 = q[iq], q[iq + 1]
            d = v[iv] * dt
            cd, sd = math.cos(d), math.sin(d)
            out[iq] = c0 * cd - s0 * sd
            out[iq + 1] = s0 * cd + c0 * sd
        else:
            out[iq] = q[iq] + v[iv] * dt


@kernel
def difference(rb: RigidBody, q0: np.ndarray, q1: np.ndarray, out: np.ndarray) -> None:
    """out (nv,): the tangent vector from q0 to q1 in unit time (pin.difference)."""
    for i in range(1, rb.parent.shape[0]):
        iq, iv = rb.idx_q[i], rb.idx_v[i]
        if rb.jtype[i] == REVOLUTE_UNBOUNDED:
            c0, s0, c1, s1 = q0[iq], q0[iq + 1], q1[iq], q1[iq + 1]
            out[iv] = math.atan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1)
        else:
            out[iv] = q1[iq] - q0[iq]


@subkernel
def world_axis(oR: np.ndarray, axis: np.ndarray, j: int) -> tuple[float, float, float]:
    """Joint j's axis in the world frame, from its world placement oR[j]."""
    a0, a1, a2 = axis[j, 0], axis[j, 1], axis[j, 2]
    return (
        oR[j, 0, 0] * a0 + oR[j, 0, 1] * a1 + oR[j, 0, 2] * a2,
        oR[j, 1, 0] * a0 + oR[j, 1, 1] * a1 + oR[j, 1, 2] * a2,
        oR[j, 2, 0] * a0 + oR[j, 2, 1] * a1 + oR[j, 2, 2] * a2,
    )


@subkernel
def frame(rb: RigidBody, w: RigidBodyWork, out: Terms, with_acc: bool) -> None:
    """End-effector placement, task coordinates, world-aligned J and, if with_acc, J-dot v."""
    fj = rb.frame_joint
    oR, op, fR, fp, rows, axis = w.oR, w.op, rb.frame_R, rb.frame_p, rb.rows, rb.axis
    jtype, idx_v, parent = rb.jtype, rb.idx_v, rb.parent
    pos, R, J, s6, s3, p_out, jdv = out.pos, out.R, out.J, w.s6, w.s3, out.p, out.Jdot_v
    for r in range(3):
        pos[r] = op[fj, r] + oR[fj, r, 0] * fp[0] + oR[fj, r, 1] * fp[1] + oR[fj, r, 2] * fp[2]
        for c in range(3):
            R[r, c] = oR[fj, r, 0] * fR[0, c] + oR[fj, r, 1] * fR[1, c] + oR[fj, r, 2] * fR[2, c]
    m = rows.shape[0]
    need_rot = False
    for k in range(m):
        if rows[k] >= 3:
            need_rot = True
    rv = s3[2]  # one view per call, outside the loops
    if need_rot:
        log3(R, rv)
    for k in range(m):
        p_out[k] = pos[rows[k]] if rows[k] < 3 else rv[rows[k] - 3]
    nv = J.shape[1]
    for k in range(m):
        for c in range(nv):
            J[k, c] = 0.0
    # the columns of the joints that support the frame; s6 row 0 holds one column
    j = fj
    while j > 0:
        x0, x1, x2 = world_axis(oR, axis, j)
        if jtype[j] == PRISMATIC:
            s6[0, 0], s6[0, 1], s6[0, 2] = x0, x1, x2
            s6[0, 3], s6[0, 4], s6[0, 5] = 0.0, 0.0, 0.0
        else:
            dx, dy, dz = pos[0] - op[j, 0], pos[1] - op[j, 1], pos[2] - op[j, 2]
            s6[0, 0] = x1 * dz - x2 * dy
            s6[0, 1] = x2 * dx - x0 * dz
            s6[0, 2] = x0 * dy - x1 * dx
            s6[0, 3], s6[0, 4], s6[0, 5] = x0, x1, x2
        jv = idx_v[j]
        for k in range(m):
            J[k, jv] = s6[0, rows[k]]
        j = parent[j]
    if not with_acc:
        return
    # classical acceleration of the frame origin at zero joint acceleration, world-aligned.
    # s6 rows: 1 frame velocity, 2 frame spatial acceleration, 3 the world-aligned result;
    # the frame's placement in its joint is passed as one-row arrays for motion_inv
    fR1, fp1, vel, acc = w.fR1, w.fp1, w.vel, w.acc
    motion_inv(fR1, fp1, 0, vel, fj, s6, 1)
    motion_inv(fR1, fp1, 0, acc, fj, s6, 2)
    u0, u1, u2, u3, u4, u5 = s6[1, 0], s6[1, 1], s6[1, 2], s6[1, 3], s6[1, 4], s6[1, 5]
    l0 = s6[2, 0] + u4 * u2 - u5 * u1
    l1 = s6[2, 1] + u5 * u0 - u3 * u2
    l2 = s6[2, 2] + u3 * u1 - u4 * u0
    for r in range(3):
        s6[3, r] = R[r, 0] * l0 + R[r, 1] * l1 + R[r, 2] * l2
        s6[3, 3 + r] = R[r, 0] * s6[2, 3] + R[r, 1] * s6[2, 4] + R[r, 2] * s6[2, 5]
    for k in range(m):
        jdv[k] = s6[3, rows[k]]


@subkernel
def joint_jacobians(rb: RigidBody, w: RigidBodyWork, out: np.ndarray) -> None:
    """out (nj - 1, 6, nv): the world-aligned Jacobian of each joint's origin (Pinocchio's
    getJointJacobian, LOCAL_WORLD_ALIGNED), from the placements in w."""
    oR, op, axis, jtype, idx_v, parent = w.oR, w.op, rb.axis, rb.jtype, rb.idx_v, rb.parent
    nv = out.shape[2]
    for j in range(1, parent.shape[0]):
        for r in range(6):
            for c in range(nv):
                out[j - 1, r, c] = 0.0
        i = j
        while i > 0:
            x0, x1, x2 = world_axis(oR, axis, i)
            c = idx_v[i]
            if jtype[i] == PRISMATIC:
                out[j - 1, 0, c], out[j - 1, 1, c], out[j - 1, 2, c] = x0, x1, x2
            else:
                dx, dy, dz = op[j, 0] - op[i, 0], op[j, 1] - op[i, 1], op[j, 2] - op[i, 2]
                out[j - 1, 0, c] = x1 * dz - x2 * dy
                out[j - 1, 1, c] = x2 * dx - x0 * dz
                out[j - 1, 2, c] = x0 * dy - x1 * dx
                out[j - 1, 3, c], out[j - 1, 4, c], out[j - 1, 5, c] = x0, x1, x2
            i = parent[i]


@kernel
def point_force_torque(
    rb: RigidBody,
    w: RigidBodyWork,
    joint: int,
    point: np.ndarray,
    force: np.ndarray,
    out: np.ndarray,
) -> None:
    """out (nv,) += J_c^T force: the joint torques of a force (3,) [N, world frame] applied
    at ``point`` (3,) [m, in the frame of ``joint``], from the placements in w."""
    oR, op, axis, jtype, idx_v, parent = w.oR, w.op, rb.axis, rb.jtype, rb.idx_v, rb.parent
    c0 = op[joint, 0] + oR[joint, 0, 0] * point[0] + oR[joint, 0, 1] * point[1]
    c0 += oR[joint, 0, 2] * point[2]
    c1 = op[joint, 1] + oR[joint, 1, 0] * point[0] + oR[joint, 1, 1] * point[1]
    c1 += oR[joint, 1, 2] * point[2]
    c2 = op[joint, 2] + oR[joint, 2, 0] * point[0] + oR[joint, 2, 1] * point[1]
    c2 += oR[joint, 2, 2] * point[2]
    f0, f1, f2 = force[0], force[1], force[2]
    i = joint
    while i > 0:
        x0, x1, x2 = world_axis(oR, axis, i)
        if jtype[i] == PRISMATIC:
            out[idx_v[i]] += x0 * f0 + x1 * f1 + x2 * f2
        else:  # the axis against the moment of the force about the joint's origin
            r0, r1, r2 = c0 - op[i, 0], c1 - op[i, 1], c2 - op[i, 2]
            out[idx_v[i]] += x0 * (r1 * f2 - r2 * f1) + x1 * (r2 * f0 - r0 * f2)
            out[idx_v[i]] += x2 * (r0 * f1 - r1 * f0)
        i = parent[i]


@kernel
def terms(
    rb: RigidBody,
    w: RigidBodyWork,
    q: np.ndarray,
    v: np.ndarray,
    out: Terms,
    full: bool = True,
) -> bool:
    """Every term of one control step at (q, v) into ``out``; g and C^T v only if ``full``.
    False if M is not positive definite (a non-physical arm or a non-finite state)."""
    placements(rb, q, w)
    crba(rb, w, out.M)
    rnea(rb, w, v, out.nle, out.g, out.Ctv, full)
    frame(rb, w, out, True)
    if out.Jj.shape[0] > 0:
        joint_jacobians(rb, w, out.Jj)
    damping, friction, bias, nle = rb.damping, out.friction, out.bias, out.nle
    for i in range(damping.shape[0]):
        friction[i] = damping[i] * v[i]
        bias[i] = nle[i] + friction[i]
    if not cholesky(out.M, w.L):
        return False
    cho_inverse(w.L, out.Minv)
    return True


@kernel
def kinematics(rb: RigidBody, w: RigidBodyWork, q: np.ndarray, out: Terms) -> None:
    """Placements at q into w, and the task position ``out.p`` (with ``pos``, ``R``) and
    Jacobian ``out.J``."""
    placements(rb, q, w)
    frame(rb, w, out, False)


@kernel
def forward_dynamics(
    rb: RigidBody,
    w: RigidBodyWork,
    v: np.ndarray,
    tau: np.ndarray,
    out: Terms,
    acc: np.ndarray,
) -> bool:
    """acc = M^-1 (tau - C v - g) at the q of the last ``kinematics`` call and v; tau holds
    every other torque. False if M is not positive definite."""
    crba(rb, w, out.M)
    rnea(rb, w, v, out.nle, out.g, out.Ctv, False)
    L, nle = w.L, out.nle
    if not cholesky(out.M, L):
        return False
    for i in range(acc.shape[0]):
        acc[i] = tau[i] - nle[i]
    cho_solve(L, acc, acc)
    return True
