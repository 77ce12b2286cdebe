"""``fdi-init``: a complete, commented experiment config for an arm fdi does not ship.

From a URDF (or an example-robot-data name), a tip frame and optionally a base frame on a
whole robot, it chooses every value the way the shipped configs were chosen, and says how
in a comment beside it (docs/arms.md, "Bringing in an arm"):

- the chain from base to tip (the rest locked), the task axes (xyz; xy for two joints);
- a working posture (``fdi.posture.working_posture``);
- the declared model: Coulomb friction of 1 % of each effort limit, the true arm 5 %
  heavier; the RK4 substeps the stiffest joint needs at that posture (a joint that would
  need more than ``MAX_SUBSTEPS_INIT`` is locked instead, and said so);
- the observer's gains designed at the posture (``fdi.gains``), the declared uncertainty
  as above;
- the fault: a bias along a fixed direction, sized from the force equivalent of the
  declared uncertainty at the tool (``Robot.force_equivalent``), within what
  the arm can hold; the person's force half of it; the fault set twice it.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ._version import __version__
from .errors import ModelError
from .plant import declared_stiffness
from .posture import working_posture
from .robot import Robot
from .robot_spec import load_robot

__all__ = ["MAX_SUBSTEPS_INIT", "InitResult", "generate"]

MAX_SUBSTEPS_INIT = 40  # a joint whose friction needs more RK4 substeps is locked
POSTURE_MARGIN = 0.15  # of each joint's range: room for what a fault makes the arm do
COULOMB_SHARE = 0.01  # the declared Coulomb friction, of each effort limit
FAULT_PER_EQUIVALENT = 10.0  # the fault, in force equivalents of the declared uncertainty
FAULT_FLOOR = 20.0  # [N]
FAULT_SHARE_OF_CAPACITY = 0.25  # at most this share of the force the arm can hold
DIRECTION = np.array([1.0, 0.8, -0.6])  # the fault's direction (then the person's: rolled)


class InitResult(NamedTuple):
    """The config's text and what was chosen (for a report or a test)."""

    text: str
    robot: Robot
    angles: np.ndarray  # (n,) the posture [rad]
    sigma_min: float  # [m]
    substeps: int
    locked_for_stiffness: tuple[str, ...]
    fault: np.ndarray  # (m,) [N]
    force_equivalent: float  # [N] along the fault's direction


def _task_axes(robot: Robot, seed: int) -> str:
    """The world axes the tip can move along (a planar arm moves in a plane), at most n."""
    rng = np.random.default_rng(seed)
    model, data = robot.model, robot.model.createData()
    reach = np.zeros(3)
    for _ in range(20):
        q = robot.random_configuration(rng)
        J = pin.computeFrameJacobian(model, data, q, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        reach = np.maximum(reach, np.linalg.norm(J[:3], axis=1))
    moving = [a for a, r in zip("xyz", reach, strict=True) if r > 1e-9 * reach.max()]
    return "".join(moving[: robot.nv])


def _vec(x: np.ndarray, digits: int = 4) -> str:
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in x) + "]"


def generate(
    source: str, tip: str, base: str | None = None, task: str | None = None, seed: int = 0
) -> InitResult:
    """The config for the arm from ``base`` (default: the URDF's root) to ``tip``."""
    if Path(source).is_file():  # the config may be written anywhere: an absolute path
        source = str(Path(source).resolve())
    extra: list[str] = []
    while True:
        probe = load_robot(source, ee_frame=tip, base=base, task="x", locked_joints=extra or None)
        m_task = task or _task_axes(probe, seed)
        robot = load_robot(
            source, ee_frame=tip, base=base, task=m_task, locked_joints=extra or None
        )
        posture = working_posture(robot, margin=POSTURE_MARGIN, seed=seed)
        fc = COULOMB_SHARE * robot.effort_limits
        stiff = declared_stiffness(robot.with_mass_scale(1.05), COULOMB_SHARE, posture.q, 1.0e-3)
        if stiff.substeps <= MAX_SUBSTEPS_INIT:
            break
        if robot.nv <= len(robot.rows):
            raise ModelError(
                f"fdi-init: joint {stiff.joint} needs {stiff.substeps} RK4 substeps and locking "
                f"it would leave fewer joints than task axes ({m_task})"
            )
        extra.append(stiff.joint)
    n, m = robot.nv, robot.m
    q0 = posture.q
    u = DIRECTION[:m] / np.linalg.norm(DIRECTION[:m])
    eq = robot.force_equivalent(q0, fc, u)
    effort = robot.effort_limits
    # what the joints can hold along u (a joint without an effort limit holds anything)
    capacity = robot.force_equivalent(q0, np.where(effort > 0, effort, np.inf), u)
    size = min(max(FAULT_PER_EQUIVALENT * eq, FAULT_FLOOR), FAULT_SHARE_OF_CAPACITY * capacity)
    fault = np.round(size * u, 2)
    person = np.round(0.5 * size * np.roll(u, 1), 2)
    bound = float(np.ceil(2.0 * size))
    locked = [
        name
        for name in load_robot(source, task="x", locked_joints=()).model.names[1:]
        if name not in robot.model.names
    ]
    text = TEMPLATE.format(
        version=__version__,
        source=source,
        tip=tip,
        base_line=f"  base: {base}                # the chain starts here; the rest is locked\n"
        if base
        else "",
        task=m_task,
        n=n,
        locked=", ".join(locked) if locked else "",
        locked_note=(f"; {', '.join(extra)} locked for stiffness" if extra else ""),
        fc=_vec(fc),
        substeps=stiff.substeps,
        stiff_joint=stiff.joint,
        stiff_rate=stiff.rate,
        null_space="  null_space: {stiffness: 25.0, damping: 10.0}   # n > m: hold the posture\n"
        if n > m
        else "",
        eq=eq,
        capacity=capacity,
        bound=bound,
        person=_vec(person),
        fault=_vec(fault),
        angles=_vec(posture.angles, 5),
        sigma=posture.sigma_min,
        candidates=posture.candidates,
        margin=POSTURE_MARGIN,
        per=FAULT_PER_EQUIVALENT,
        floor=FAULT_FLOOR,
        share=FAULT_SHARE_OF_CAPACITY,
    )
    return InitResult(
        text, robot, posture.angles, posture.sigma_min, stiff.substeps, tuple(extra), fault, eq
    )


TEMPLATE = """\
# Generated by fdi-init (fdi {version}) for {source}; every value says how it was chosen
# (docs/arms.md, "Bringing in an arm"). Run it with: fdi-sim --robot <this file>
robot:
  source: {source}
  ee_frame: {tip}                # the tip: where the person's force and the sensor act
{base_line}  task: {task}                   # n = {n} joints: the axes the tip moves along
  locked_joints: [{locked}]      # off the chain{locked_note}
  gravity: [0.0, 0.0, -9.81]
  viscous_friction: urdf         # the URDF's joint damping

plant:                           # the true arm: the model and what it does not know
  coulomb:                       # declared: 1 % of each joint's effort limit [N m]
    positive: {fc}
    negative: {fc}
    velocity: 0.01
  mass_scale: 1.05               # every link 5 % heavier than the model (observer: mass_error)
  substeps: auto                 # {substeps}: {stiff_joint} is the stiffest ({stiff_rate:.0f} 1/s)

controller:                      # the shipped arms' impedance (docs/arms.md)
  impedance: {{inertia: 2.0, damping: 60.0, stiffness: 500.0}}
  kp: 5000.0
  kv: 200.0
  singularity: {{sigma_min: 0.02, damping_max: 0.02}}
{null_space}
observer:
  lambda: {{minimum: 300.0}}       # fdi.gains.design_lambda at the posture
  gamma: {{time_constant: 0.01}}   # fdi.gains.design_gamma at the posture
  dead_zone: {{kind: constant, value: 0.0}}   # gated: adapt once the robust alarm latched
  detection: {{kind: bound, margin: 0.1, test: componentwise}}
  uncertainty:
    torque_bound: {fc}   # the declared Coulomb model
    mass_error: 0.05
    force_rate: 2000.0           # a person's force changes at most this fast [N/s]
  gate: detection
  projection: {{kind: box, lower: -{bound:g}, upper: {bound:g}}}   # twice the fault's size [N]
  isolation: 1.0

accommodation: {{activation: after_detection, correct_feedforward: true}}

interaction: {{kind: tanh, amplitude: {person}, rate: 0.2}}   # half the fault's size [N]

trajectory: {{kind: hold}}

# the best sigma_min(J) ({sigma:.3f} m) of {candidates} postures {margin:.0%} of each range
# inside the limits, holding the arm up within half of each effort limit
initial:
  q: {angles}
  v: 0.0

# the fault: {per:g} force equivalents of the declared uncertainty along its direction
# ({eq:.3g} N each), at least {floor:g} N, at most {share:.0%} of what the joints
# can hold along it ({capacity:.3g} N)
fault: {{kind: bias, onset: 2.0, value: {fault}}}

simulation: {{dt: 1.0e-3, horizon: 10.0, seed: 0}}

output: {{plots: true}}
"""


def write(result: InitResult, out: Path) -> Path:
    from .results import atomic_write

    return atomic_write(out, lambda f: f.write(result.text.encode()))
