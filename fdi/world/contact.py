"""A person touching the arm away from the wrist sensor: the config's ``contact`` section.

The wrist sensor does not measure it; the plant feels it through the Jacobian of the point
it acts on, tau = J_c^T F (``rigid_body.point_force_torque`` in the compiled plant,
Pinocchio's joint Jacobian in the reference one). Sign: F is the force applied ON the arm
[N, world frame], the natural way to say where a person pushes (the interaction force of
Eq. (1) is the reverse, the force the end effector exerts on the person).

``force`` is three numbers (held from the onset) or a time profile of the interaction
kinds (``tanh``, ``constant``, ``step``, ``ramp``, ``sine``) with three axes, whose clock
starts at the contact's onset. It acts over [onset, onset + duration).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..core.frozen import record
from ..core.jit import kernel
from ..core.kinds import Dims
from .interaction import INTERACTIONS, Constant, Interaction, interaction_force

if TYPE_CHECKING:
    from ..core.schema import Section
    from ..model.robot import Robot

__all__ = [
    "Contact",
    "ContactParams",
    "contact_force",
    "contact_params",
    "no_contact",
    "parse_contact",
]


@record
class Contact:
    """link: a URDF link or frame name; point (3,) [m] in that frame; force: the profile of
    the force on the arm (3 world axes) [N]; onset [s]; duration [s] (inf: to the end)."""

    link: str
    point: np.ndarray
    force: Interaction
    onset: float
    duration: float = math.inf


class ContactParams(NamedTuple):
    """The contact as the plant's kernels read it (joint 0: no contact)."""

    joint: int  # the Pinocchio joint that carries the link
    point: np.ndarray  # (3,) the point in that joint's frame [m]
    code: int  # the force profile's interaction kind
    p: np.ndarray  # its parameters
    onset: float  # [s]
    end: float  # [s]


def parse_contact(sec: Section, robot: Robot) -> Contact | None:
    """The ``contact`` section (absent: None), checked against the arm's frames."""
    if not sec.data:
        sec.done()
        return None
    link = sec.string("link")
    model = robot.model
    if not model.existFrame(link):
        bodies = ", ".join(f.name for f in model.frames if f.type == pin.FrameType.BODY)
        raise ConfigError(f"{sec.key('link')}: no frame {link!r} in the model; bodies: {bodies}")
    if model.frames[model.getFrameId(link)].parentJoint == 0:
        raise ConfigError(
            f"{sec.key('link')}: {link!r} is moved by no joint of the arm (the base, or a part "
            "locked with it): a push there reaches no joint"
        )
    point = sec.vector("point", 3, broadcast=False) if sec.has("point") else np.zeros(3)
    raw = sec.raw("force")
    dims = Dims(n=robot.nv, m=3, nq=robot.nq)
    if isinstance(raw, list):
        force: Interaction = Constant(sec.vector("force", 3, broadcast=False))
    else:
        sub = sec.section("force")
        force = INTERACTIONS.parse(sub, dims)
        if force.state_dependent or force.kind == "none":
            raise ConfigError(
                f"{sec.key('force')}: kind {force.kind!r} is not a time profile; expected one "
                "of constant, ramp, sine, step, tanh, or three numbers [N]"
            )
        sub.done()
    onset = sec.number("onset", nonneg=True)
    duration = sec.optional_number("duration", positive=True)
    sec.done()
    return Contact(str(link), point, force, onset, math.inf if duration is None else duration)


def no_contact() -> ContactParams:
    """The kernels' view of no contact (joint 0)."""
    return ContactParams(0, np.zeros(3), 0, np.zeros(0), 0.0, 0.0)


def contact_params(contact: Contact | None, robot: Robot) -> ContactParams:
    """The kernels' view of the contact on ``robot`` (the true arm)."""
    if contact is None:
        return no_contact()
    model = robot.model
    frame = model.frames[model.getFrameId(contact.link)]
    at = frame.placement.act(np.asarray(contact.point, dtype=float))  # in the joint's frame
    return ContactParams(
        int(frame.parentJoint),
        np.ascontiguousarray(at, dtype=float),
        int(contact.force.code),
        np.ascontiguousarray(contact.force.params(), dtype=float),
        float(contact.onset),
        float(contact.onset + contact.duration),
    )


@kernel
def contact_force(C: ContactParams, t: float, scratch: np.ndarray, out: np.ndarray) -> bool:
    """out (3,) = the contact's force on the arm at t [N, world]; False when none acts."""
    if C.joint == 0 or t < C.onset or t >= C.end:
        for i in range(3):
            out[i] = 0.0
        return False
    interaction_force(C.code, C.p, t - C.onset, scratch, scratch, out)
    return True
