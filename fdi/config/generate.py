"""``fdi-init``: a complete, commented experiment config for an arm fdi does not ship.

From a URDF (or an example-robot-data name), a tip frame and optionally a base frame on a
whole robot, it chooses every value the way the shipped configs were chosen, and says how
in a comment beside it (docs/arms.md, "Bringing in an arm"):

- the chain from base to tip (the rest locked), the task axes (xyz; xy for two joints);
- a working posture (``fdi.model.posture.working_posture``);
- the declared model: Coulomb friction of 1 % of each effort limit, the true arm 5 %
  heavier; the RK4 substeps the stiffest joint needs at that posture (a joint that would
  need more than ``MAX_SUBSTEPS_INIT`` is locked instead, and said so);
- the observer's gains designed at the posture (``fdi.observers.gains``), the declared uncertainty
  as above; for n > m, null-space posture gains the declared friction cannot defeat
  (``fdi.control.null_space.design_null_space``);
- the fault: a bias along a fixed direction, sized from the force equivalent of the
  declared uncertainty at the tool (``Robot.force_equivalent``), then raised to twice
  the minimum detectable bias measured along it by short simulations
  (``fdi.minimum_detectable_bias``), within what the arm can hold; the person's force half
  of it; the fault set twice it.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._version import __version__
from ..control.null_space import NullSpaceGains, design_null_space
from ..core.errors import ModelError
from ..io.yaml import read_yaml
from ..model.posture import working_posture
from ..model.robot import Robot
from ..model.spec import load_robot
from ..model.stiffness import declared_stiffness
from ..sim.detectability import minimum_detectable_bias
from .experiment import parse_config

__all__ = ["MAX_SUBSTEPS_INIT", "InitResult", "generate"]

MAX_SUBSTEPS_INIT = 40  # a joint whose friction needs more RK4 substeps is locked
POSTURE_MARGIN = 0.15  # of each joint's range: room for what a fault makes the arm do
COULOMB_SHARE = 0.01  # the declared Coulomb friction, of each effort limit
FAULT_PER_EQUIVALENT = 10.0  # the fault, in force equivalents of the declared uncertainty
FAULT_FLOOR = 20.0  # [N]
FAULT_SHARE_OF_CAPACITY = 0.25  # at most this share of the force the arm can hold
DIRECTION = np.array([1.0, 0.8, -0.6])  # the fault's direction (then the person's: rolled)
NULL_DEVIATION = 0.02  # [rad] the farthest the declared friction may hold the self-motion
DETECTION_WINDOW = 0.2  # [s] a fault counts as detectable when detected this soon
MDB_FACTOR = 2.0  # the fault is at least this many minimum detectable biases
FAULT_MAX_SHARE = 0.5  # ... when that is more than the first share, at most this share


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
    null_space: NullSpaceGains | None  # n > m: the controller's posture gains
    minimum_detectable: float  # [N] measured along the fault's direction (inf: none)
    warnings: tuple[str, ...]  # what the user should know before running it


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
    if base is not None and base == tip:
        raise ModelError(
            f"--tip: {tip!r} is --base too; the arm runs from --base to a frame it moves"
        )
    arm = load_robot(source, ee_frame=tip, base=base, task="x")
    if arm.model.frames[arm.frame_id].parentJoint == 0:
        raise ModelError(
            f"--tip: no joint moves {tip!r} (it is fixed to the root); give a frame at the "
            "end of the arm (fdi-robots lists the body frames)"
        )
    _require_effort_limits(arm)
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
                f"joint {stiff.joint} needs {stiff.substeps} RK4 substeps and locking "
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
    cap = FAULT_SHARE_OF_CAPACITY * capacity
    size = min(max(FAULT_PER_EQUIVALENT * eq, FAULT_FLOOR), cap)
    null = design_null_space(robot, q0, fc, NULL_DEVIATION) if n > m else None
    locked = [
        name
        for name in load_robot(source, task="x", locked_joints=()).model.names[1:]
        if name not in robot.model.names
    ]
    fields = dict(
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
        null_space=NULL_TEMPLATE.format(
            k=null.stiffness, d=null.damping, dev=null.deviation, mass=null.mass
        )
        if null is not None
        else "",
        angles=_vec(posture.angles, 5),
        sigma=posture.sigma_min,
        candidates=posture.candidates,
        margin=POSTURE_MARGIN,
    )
    rule = (
        f"# the fault: {FAULT_PER_EQUIVALENT:g} force equivalents of the declared uncertainty "
        f"along its direction\n# ({eq:.3g} N each), at least {FAULT_FLOOR:g} N, at most "
        f"{FAULT_SHARE_OF_CAPACITY:.0%} of what the joints\n# can hold along it ({capacity:.3g} N)"
    )
    # the static force equivalent ignores how M^-1 spreads a light wrist's friction bound
    # over the other joints' thresholds; a short simulation measures what is detected
    first = TEMPLATE.format(**fields, **_fault_fields(size, u, rule))
    mdb = float(
        minimum_detectable_bias(
            parse_config(read_yaml(first, "fdi-init"), name="fdi-init"),
            [u],
            window=DETECTION_WINDOW,
            max_bias=FAULT_MAX_SHARE * capacity,
            tolerance=0.05,
            workers=1,  # one direction: a run per round, no threaded loop to load
        )[0]
    )
    warnings: list[str] = []
    top = FAULT_MAX_SHARE * capacity
    if not np.isfinite(mdb):
        rule += (
            f";\n# measured: no bias up to {top:.3g} N ({FAULT_MAX_SHARE:.0%} of what the joints "
            f"hold) is detected within {DETECTION_WINDOW:g} s of\n# its onset here "
            "(fdi.minimum_detectable_bias)"
        )
        warnings.append(
            f"no bias along the fault's direction up to {top:.3g} N ({FAULT_MAX_SHARE:.0%} of "
            f"what the joints hold) is detected within {DETECTION_WINDOW:g} s at this posture: "
            "expect no detection; try another --seed, or declare less uncertainty"
        )
    elif MDB_FACTOR * mdb > size:
        size = min(MDB_FACTOR * mdb, top)
        rule += (
            f";\n# raised to {MDB_FACTOR:g} times the smallest bias along it that is detected "
            f"within {DETECTION_WINDOW:g} s here\n# ({mdb:.3g} N, fdi.minimum_detectable_bias)"
            + (f", at most {FAULT_MAX_SHARE:.0%} of what the joints hold" if size == top else "")
        )
    else:
        rule += (
            f";\n# measured: the smallest bias along it detected within {DETECTION_WINDOW:g} s "
            f"here is {mdb:.3g} N"
        )
    fault_fields = _fault_fields(size, u, rule)
    return InitResult(
        TEMPLATE.format(**fields, **fault_fields),
        robot,
        posture.angles,
        posture.sigma_min,
        stiff.substeps,
        tuple(extra),
        np.round(size * u, 2),
        eq,
        null,
        mdb,
        tuple(warnings),
    )


def _require_effort_limits(robot: Robot) -> None:
    """Every share fdi-init takes (friction, the posture's gravity check, the fault) is of
    the joints' effort limits: a chain joint without one is refused, by name."""
    model, effort = robot.model, robot.effort_limits  # (n,) 0 where the URDF gives none
    missing = [
        model.names[j]
        for j in range(1, model.njoints)
        if model.joints[j].nv
        and not np.all(effort[model.idx_vs[j] : model.idx_vs[j] + model.nvs[j]] > 0)
    ]
    if missing:
        raise ModelError(
            f"joint{'s' if len(missing) > 1 else ''} {', '.join(missing)} of the chain "
            "ha" + ("ve" if len(missing) > 1 else "s") + " no effort limit in the URDF "
            "(<limit effort=...> missing or 0): the declared friction, the posture's gravity "
            "check and the fault's size are shares of it; give the URDF its effort limits"
        )


def _fault_fields(size: float, u: np.ndarray, rule: str) -> dict[str, str]:
    """The fault of this size along u, the person's force (half of it, along u rolled) and
    the fault set (twice it), as template fields."""
    return dict(
        fault=_vec(np.round(size * u, 2)),
        person=_vec(np.round(0.5 * size * np.roll(u, 1), 2)),
        bound=f"{np.ceil(2.0 * size):g}",
        fault_rule=rule,
    )


NULL_TEMPLATE = """\
  # n > m: hold the posture (fdi.control.null_space.design_null_space); the declared
  # friction can hold the self-motion (lightest inertia {mass:.3g} kg m^2) at most
  # {dev:.3g} rad off it
  null_space: {{stiffness: {k:.1f}, damping: {d:.1f}}}
"""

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
  lambda: {{minimum: 300.0}}       # fdi.observers.gains.design_lambda at the posture
  gamma: {{time_constant: 0.01}}   # fdi.observers.gains.design_gamma at the posture
  dead_zone: {{kind: constant, value: 0.0}}   # gated: adapt once the robust alarm latched
  detection: {{kind: bound, margin: 0.1, test: componentwise}}
  uncertainty:
    torque_bound: {fc}   # the declared Coulomb model
    mass_error: 0.05
    force_rate: 2000.0           # a person's force changes at most this fast [N/s]
  gate: detection
  projection: {{kind: box, lower: -{bound}, upper: {bound}}}   # twice the fault's size [N]
  isolation: 1.0

accommodation: {{activation: after_detection, correct_feedforward: true}}

interaction: {{kind: tanh, amplitude: {person}, rate: 0.2}}   # half the fault's size [N]

trajectory: {{kind: hold}}

# the best sigma_min(J) ({sigma:.3f} m) of {candidates} postures {margin:.0%} of each range
# inside the limits, holding the arm up within half of each effort limit
initial:
  q: {angles}
  v: 0.0

{fault_rule}
fault: {{kind: bias, onset: 2.0, value: {fault}}}

simulation: {{dt: 1.0e-3, horizon: 10.0, seed: 0}}

output: {{plots: true}}
"""


def write(result: InitResult, out: Path, replace: bool = False) -> Path:
    """The config at ``out``, atomically; an existing file only with ``replace``."""
    from ..io.atomic import atomic_write

    return atomic_write(out, lambda f: f.write(result.text.encode()), replace=replace)
