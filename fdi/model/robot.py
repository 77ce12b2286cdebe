"""The model layer: M, C, g, F and the task kinematics of any URDF arm, through Pinocchio.

Everything is expressed in the world-aligned frame of the end effector
(``pin.LOCAL_WORLD_ALIGNED``): the origin moves with the end effector, the axes stay those
of the world. The rows kept are those named by the task string (``"xy"``, ``"xyz"``, ...).
How an arm is found and built (a URDF, an example-robot-data name, a config) is
``fdi.model.spec``.
Conventions are in docs/model.md.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.errors import ModelError
from ..core.kinds import Dims
from . import rigid_body
from .rigid_body import RigidBody, Terms

__all__ = ["AXIS_NAMES", "Robot", "Terms", "default_ee_frame", "frame_id", "parse_task"]

_LWA = pin.LOCAL_WORLD_ALIGNED
_LINEAR = {"x": 0, "y": 1, "z": 2}
_ANGULAR = {"r": 3, "p": 4, "y": 5}  # rotation about the world x, y, z axes
_TASK_RE = re.compile(r"^(x?y?z?)(r?p?y?)$")
# the name of each row of the 6-D frame quantities: rotations about the world axes
AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def parse_task(task: str) -> tuple[int, ...]:
    """Rows of the 6-D world-aligned frame Jacobian selected by a task string.

    Linear axes come first, from ``x``, ``y``, ``z`` in that order (rows 0 to 2);
    orientation axes follow, from ``r``, ``p``, ``y``: rotation about the world x, y and z
    axes (rows 3 to 5), as in ``"xyzrpy"`` or ``"xyy"`` (x, y and rotation about z). The
    orientation error is the log map of the rotation error, not a difference of angles.
    """
    match = _TASK_RE.match(task) if isinstance(task, str) else None
    if not task or match is None:
        raise ModelError(
            f"task: got {task!r}, expected linear axes from 'xyz' in order (such as 'xy' or "
            "'xyz'), optionally followed by orientation axes from 'rpy'"
        )
    linear, angular = match.groups()
    return tuple(_LINEAR[a] for a in linear) + tuple(_ANGULAR[a] for a in angular)


def frame_id(model: pin.Model, name: str) -> int:
    """The id of frame ``name``; when several frames share it (a fixed joint and its child
    link, as in Z1's URDF), the body frame, else the first."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


class Robot:
    """An arm with a chosen end-effector frame and task axes.

    nq: size of a configuration; nv: size of a velocity (nq != nv for continuous joints);
    m: task dimension. One ``pin.Data`` is kept per Robot, so a Robot is not thread-safe:
    build one per thread. ``model`` is this Robot's own; to add a frame (a sensor's, say),
    add it to a copy and build a new Robot from that, since the Robot's ``pin.Data`` and
    compiled arrays are made for the model as it was.
    """

    def __init__(
        self,
        model: pin.Model,
        ee_frame: str,
        task: str = "xyz",
        viscous_friction: Sequence[float] | np.ndarray | float | None = None,
        name: str = "",
    ) -> None:
        rows = parse_task(task)
        if not model.existFrame(ee_frame):
            # getFrameId would return nframes silently and the Jacobian call would segfault.
            names = ", ".join(f.name for f in model.frames)
            raise ModelError(f"ee_frame: no frame {ee_frame!r} in the model; frames are: {names}")
        if len(rows) > model.nv:
            raise ModelError(
                f"task: {task!r} has m={len(rows)} axes but the arm has only nv={model.nv} "
                "joints; a task may not be larger than nv"
            )
        if viscous_friction is None:
            damping = np.array(model.damping, dtype=float)
        else:
            given = np.asarray(viscous_friction, dtype=float)
            if given.shape not in ((), (model.nv,)):
                raise ModelError(
                    f"viscous_friction: got {given.tolist()}, expected a number or "
                    f"nv={model.nv} numbers [N m s/rad]"
                )
            damping = np.broadcast_to(given, (model.nv,)).copy()
        if np.any(damping < 0) or not np.all(np.isfinite(damping)):
            raise ModelError(f"viscous_friction: got {damping.tolist()}, expected finite >= 0")
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.ee_frame = ee_frame
        self.task = task
        self.frame_id = frame_id(model, ee_frame)
        self.rows = rows
        self.nq: int = model.nq  # size of a configuration
        self.nv: int = model.nv  # size of a velocity
        self.m: int = len(rows)  # task dimension
        self._rows = np.array(rows, dtype=int)  # fancy index: always returns a copy
        # (task index, world axis) of each rotation entry of the task, (k, 2)
        self.rotations = np.array(
            [(i, r - 3) for i, r in enumerate(rows) if r >= 3], dtype=int
        ).reshape(-1, 2)
        self.angular = self.rotations[:, 0]
        self.damping = damping  # (nv,) diagonal of F [N m s/rad]
        self._zero_v = np.zeros(model.nv)
        # revolute and prismatic joints only: the configuration space is a vector space,
        # where pin.integrate and pin.difference reduce to + and - (checked by the tests)
        self.euclidean = all(
            j.nq == 1
            and j.nv == 1
            and j.shortname().startswith(("JointModelR", "JointModelP"))
            and "RUB" not in j.shortname()
            for j in model.joints[1:]
        )

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, m={self.m}, "
            f"ee_frame={self.ee_frame!r}, task={self.task!r})"
        )

    @property
    def dims(self) -> Dims:
        """What a config's kinds need to know of the arm when they are parsed."""
        return Dims(self.nv, self.m, self.nq, tuple(int(i) for i in self.angular))

    @property
    def axis_names(self) -> list[str]:
        """The task axes' names, in task order: x, y, z, rx, ry, rz (rotations about the
        world axes), as summaries and logs name them."""
        return [AXIS_NAMES[r] for r in self.rows]

    # -- dynamics -------------------------------------------------------------------------
    @property
    def effort_limits(self) -> np.ndarray:
        """The joints' effort limits (n,) [N m or N]; 0 where the URDF gives none."""
        effort = np.nan_to_num(np.asarray(self.model.effortLimit, dtype=float), posinf=0.0)
        return np.maximum(effort, 0.0)

    def force_equivalent(self, q: np.ndarray, torque_bound: np.ndarray, u: np.ndarray) -> float:
        """The largest force [N] along the unit task direction u (m,) at q (nq,) whose joint
        torques J^T u f stay within torque_bound (n,) [N m] on every joint: the force a
        declared torque uncertainty can hide (or, with the effort limits, what the joints
        can hold along u). inf when u moves no joint."""
        Ju = self.jacobian(q).T @ np.asarray(u, dtype=float)  # (n,)
        bound = np.asarray(torque_bound, dtype=float)
        seen = np.abs(Ju) > 1e-12
        if not np.any(seen):
            return float("inf")
        return float(np.min(bound[seen] / np.abs(Ju[seen])))

    def describe(self) -> dict[str, Any]:
        """What a summary.json says of the arm: name, sizes, end-effector frame, task."""
        return {
            "name": self.name,
            "nq": self.nq,
            "nv": self.nv,
            "m": self.m,
            "ee_frame": self.ee_frame,
            "task": self.task,
            "axes": self.axis_names,  # the order of every per-axis list of the summary
        }

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), (nv, nv), symmetric positive definite."""
        return pin.crba(self.model, self.data, q).copy()

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v), (nv, nv), Pinocchio's Christoffel form: Mdot - 2C is skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q), (nv,) [N m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def viscous_friction(self, v: np.ndarray) -> np.ndarray:
        """F v, (nv,) [N m]; F is diagonal."""
        return self.damping * v

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Acceleration M^-1 (tau - C v - g), (nv,); tau includes every other torque."""
        return pin.aba(self.model, self.data, q, v, tau).copy()  # aba returns data.ddq

    # -- kinematics -----------------------------------------------------------------------
    def _coordinates(self, placement: pin.SE3) -> np.ndarray:
        """Task coordinates (m,): the position, and log3(R) for rotation entries."""
        if not self.angular.size:
            return placement.translation[self._rows]
        return np.concatenate([placement.translation, pin.log3(placement.rotation)])[self._rows]

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector task coordinates, (m,): position [m]; for rotation entries, the
        components of log3(R) [rad], for display only: errors use ``task_error``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self._coordinates(self.data.oMf[self.frame_id])

    def ee_rotation(self, q: np.ndarray) -> np.ndarray:
        """End-effector orientation R (3, 3) in the world frame."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id].rotation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian dp/dq in the world-aligned frame, (m, nv)."""
        J6 = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)
        return J6[self._rows, :]

    def jacobian_dot_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dJ/dt v, (m,) [m/s^2]: the end-effector acceleration when the joint one is zero."""
        pin.forwardKinematics(self.model, self.data, q, v, self._zero_v)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id, _LWA)
        return acc.vector[self._rows]

    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m,) [m] and Jacobian (m, nv) together, from one forward pass."""
        model, data, fid = self.model, self.data, self.frame_id
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, _LWA)[self._rows, :]
        return self._coordinates(data.oMf[fid]), J

    def terms(self, q: np.ndarray, v: np.ndarray, joints: bool = False) -> Terms:
        """Every term of one control step at (q, v), from Pinocchio (the reference for the
        compiled ``rigid_body.terms``, which fills the same record); joints: with the
        joint Jacobians ``Jj``."""
        model, data, fid, rows = self.model, self.data, self.frame_id, self._rows
        # one pass: M, nle, the joint Jacobians, placements and, from its RNEA sweep with
        # zero acceleration, the bias accelerations that make Jdot v
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        jdv = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector[rows]
        J = pin.getFrameJacobian(model, data, fid, _LWA)[rows, :]
        placement = data.oMf[fid]
        p = self._coordinates(placement)
        R = _c(placement.rotation)
        pos = _c(placement.translation)
        M = _c(data.M)
        nle = _c(data.nle)
        Minv = np.triu(pin.computeMinverse(model, data, q))  # Pinocchio fills the upper part
        Minv = _c(Minv + np.triu(Minv, 1).T)
        friction = self.damping * v
        g = _c(pin.computeGeneralizedGravity(model, data, q))
        Ctv = _c(pin.computeCoriolisMatrix(model, data, q, v).T @ v)
        Jj = np.empty((model.njoints - 1 if joints else 0, 6, model.nv))
        for j in range(Jj.shape[0]):  # computeAllTerms computed the joint Jacobians
            Jj[j] = pin.getJointJacobian(model, data, j + 1, _LWA)
        return Terms(
            M, Minv, nle, g, Ctv, friction, nle + friction, _c(p), _c(J), _c(jdv), R, pos, Jj
        )

    @functools.cached_property
    def compiled(self) -> RigidBody | None:
        """The arm as arrays for the compiled kernels, or None if it has joints they do not
        handle (``unsupported_joints``)."""
        if self.unsupported_joints:
            return None
        return rigid_body.export(self.model, self.frame_id, self.rows, self.damping)

    @functools.cached_property
    def unsupported_joints(self) -> tuple[str, ...]:
        """The joints the compiled kernels do not handle (name and Pinocchio type)."""
        return tuple(rigid_body.unsupported_joints(self.model))

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Position limits (nq,), (nq,); -inf and inf where a joint has none (continuous)."""
        lo = np.array(self.model.lowerPositionLimit, dtype=float)
        hi = np.array(self.model.upperPositionLimit, dtype=float)
        unbounded = ~(np.isfinite(lo) & np.isfinite(hi) & (hi > lo))
        for j in self.model.joints[1:]:
            if j.nq != 1:  # cos/sin pairs are not limited coordinates
                unbounded[j.idx_q : j.idx_q + j.nq] = True
        lo[unbounded], hi[unbounded] = -np.inf, np.inf
        return lo, hi

    # -- configurations -------------------------------------------------------------------
    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float = 1.0) -> np.ndarray:
        """The configuration reached from q at velocity v after dt [s], on the joint manifold."""
        if self.euclidean:
            return q + v * dt
        return pin.integrate(self.model, q, v * dt)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """The tangent vector (nv,) that leads from q0 to q1 in unit time."""
        if self.euclidean:
            return q1 - q0
        return pin.difference(self.model, q0, q1)

    def neutral(self) -> np.ndarray:
        """The neutral configuration, (nq,)."""
        return pin.neutral(self.model)

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """A configuration drawn with ``rng``, within joint limits shrunk by ``margin`` [rad].

        Unbounded revolute joints (stored as cos/sin) draw an angle in [-pi, pi).
        Joints with no usable limits draw from [-pi, pi).
        """
        q = self.neutral()
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        for joint in self.model.joints[1:]:
            iq, nq = joint.idx_q, joint.nq
            if nq == 2 and joint.nv == 1:
                angle = rng.uniform(-np.pi, np.pi)
                q[iq : iq + 2] = np.cos(angle), np.sin(angle)
                continue
            for k in range(iq, iq + nq):
                a, b = lo[k], hi[k]
                if not (np.isfinite(a) and np.isfinite(b) and b > a):
                    a, b = -np.pi, np.pi
                q[k] = rng.uniform(a + margin, b - margin) if b - a > 2 * margin else 0.5 * (a + b)
        return q

    def with_mass_scale(self, scale: float) -> Robot:
        """A copy whose link masses and inertias are all multiplied by ``scale``."""
        if not (np.isfinite(scale) and scale > 0):
            raise ModelError(f"mass_scale: got {scale!r}, expected a finite number > 0")
        model = self.model.copy()
        for i in range(1, model.njoints):
            inertia = model.inertias[i]
            model.inertias[i] = pin.Inertia(
                inertia.mass * scale, inertia.lever.copy(), inertia.inertia * scale
            )
        return Robot(model, self.ee_frame, self.task, self.damping, self.name)


def _c(a: Any) -> np.ndarray:
    """A C-contiguous float64 copy: the one array type the compiled kernels are built for."""
    return np.array(a, dtype=float, order="C", copy=True)


def default_ee_frame(model: pin.Model) -> str:
    """The suggested end effector of a URDF: its last body frame (the tip of the chain)."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY][-1]
