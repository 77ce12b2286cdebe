"""What arms can be loaded, and what a URDF holds: joints, limits, frames, and its problems.

The URDF is read twice, on purpose. yourdfpy reads the file as written (joint types,
limits, dynamics, inertials), which is what a person checks. Pinocchio builds the model
fdi will run (nq, nv, frames, locked joints).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

from ..core.errors import ModelError
from ..model.posture import Posture, working_posture
from ..model.robot import default_ee_frame
from ..model.robot_data import ARMS, REFUSED, ArmEntry, Refusal, arm_entry, robot_data_dir
from ..model.spec import load_robot
from ..model.stiffness import Stiffness, declared_stiffness

__all__ = ["ArmReport", "JointInfo", "arm_report", "list_arms", "refused_robots"]


@dataclass(frozen=True)
class JointInfo:
    """A moving joint as the URDF writes it. Limits in rad or m; effort in N m or N;
    velocity in rad/s or m/s; damping in N m s/rad. None where the URDF gives none.
    index: its place in the joint vector (v) of the model, None when it is locked;
    urdf_index: its place among the URDF's moving joints, in file order."""

    name: str
    type: str
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    damping: float | None
    index: int | None = None
    urdf_index: int = 0


@dataclass(frozen=True)
class ArmReport:
    """One arm: its URDF, model sizes after locking, joints, body frames, suggestions and
    the problems found in the URDF (empty when none)."""

    name: str
    urdf: str
    nq: int
    nv: int
    locked_joints: tuple[str, ...]
    joints: tuple[JointInfo, ...]
    body_frames: tuple[str, ...]
    suggested_ee_frame: str
    problems: tuple[str, ...]
    stiffness: Stiffness | None = None  # the stiffest joint at neutral, 1 kHz (arm_report)
    coulomb: float = 0.01  # the Coulomb friction the stiffness check declared, of effort
    chain: tuple[str, ...] = ()  # the joints that move, base to tip
    posture: Posture | None = None  # a working posture (with a tip)
    # (m,) [N]: along each task axis at that posture, the force equivalent of the declared
    # Coulomb friction (Robot.force_equivalent)
    force_equivalent: tuple[float, ...] = ()


def _float(x: Any) -> float | None:
    try:
        return None if x is None else float(x)  # yourdfpy keeps some values as strings
    except (TypeError, ValueError):
        return None


def _problems(urdf: yourdfpy.URDF) -> list[str]:
    """Checks that a dynamics user needs: limits on moving joints, physical inertials."""
    found = []
    for j in urdf.robot.joints:
        if j.type in ("revolute", "prismatic"):
            lim = j.limit
            if lim is None or lim.lower is None or lim.upper is None:
                found.append(f"joint {j.name!r}: {j.type} without position limits")
            elif lim.lower >= lim.upper:
                found.append(f"joint {j.name!r}: lower limit {lim.lower} >= upper {lim.upper}")
            if lim is not None and (lim.effort is None or lim.effort <= 0):
                found.append(f"joint {j.name!r}: effort limit {lim.effort}, expected > 0")
    for link in urdf.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        inertia = np.asarray(inertial.inertia, dtype=float)
        mass = inertial.mass or 0.0
        if mass == 0.0 and not inertia.any():
            continue  # a massless frame link: valid, and common for tool frames
        if mass <= 0:
            found.append(f"link {link.name!r}: mass {inertial.mass}, expected > 0")
            continue
        eig = np.linalg.eigvalsh(inertia)
        if eig.min() <= 0:
            found.append(f"link {link.name!r}: inertia not positive definite (eigenvalues {eig})")
        elif 2 * eig.max() > eig.sum() * (1 + 1e-9):  # a + b >= c for the principal moments
            found.append(f"link {link.name!r}: principal inertias {eig} violate a + b >= c")
    return found


def _resolve(source: str | os.PathLike[str]) -> tuple[str, Path, tuple[str, ...]]:
    text = os.fspath(source)
    if text.endswith(".urdf") or "/" in text or os.sep in text:
        path = Path(text)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {text!r}")
        return path.stem, path, ()
    entry = arm_entry(text)
    return text, robot_data_dir() / entry.urdf, entry.locked_joints


def arm_report(
    source: str | os.PathLike[str],
    coulomb: float = 0.01,
    tip: str | None = None,
    base: str | None = None,
) -> ArmReport:
    """Inspect an example-robot-data arm by name, or any URDF by path. coulomb: the
    Coulomb friction the stiffness check declares, as a fraction of each joint's effort
    limit (0.01: what the shipped configs declare), regularised over 0.01 rad/s. tip,
    base: the arm of a whole robot, the chain from base to tip (``load_robot``); with a
    tip, the report has a working posture (``fdi.model.posture.working_posture``)."""
    name, path, locked = _resolve(source)
    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # yourdfpy raises lxml and its own errors
        raise ModelError(f"malformed URDF {str(path)!r}: {exc}") from None
    entry = ARMS.get(name) if not str(source).endswith(".urdf") else None
    base = base or (entry.base if entry else None)  # an arm of a whole robot, by name
    tip = tip or (entry.ee_frame if entry and entry.base else None)
    # a task of 1 axis is always possible: it builds the model without assuming a size
    where = path if entry is None else name
    robot = load_robot(
        where, task="x", locked_joints=None if base else locked, ee_frame=tip, base=base
    )
    if base:  # the joints off the chain
        kept = set(robot.model.names[1:])
        locked = tuple(
            j.name for j in urdf.robot.joints if j.type != "fixed" and j.name not in kept
        )
    posture = None
    equivalent: tuple[float, ...] = ()
    if tip is not None:
        task = "xyz" if robot.nv >= 3 else "xy"
        arm = load_robot(
            where, task=task, locked_joints=None if base else locked, ee_frame=tip, base=base
        )
        posture = working_posture(arm)
        declared = coulomb * arm.effort_limits
        equivalent = tuple(
            arm.force_equivalent(posture.q, declared, np.eye(arm.m)[k]) for k in range(arm.m)
        )
    model = robot.model
    moving = [j for j in urdf.robot.joints if j.type != "fixed"]
    # the joint vector's order, which per-joint config values follow (the URDF's file order
    # may differ: Pinocchio orders joints depth first from the root); locked joints last
    place = {model.names[i]: model.joints[i].idx_v for i in range(1, model.njoints)}
    joints = tuple(
        sorted(
            (
                JointInfo(
                    j.name,
                    j.type,
                    _float(j.limit.lower) if j.limit else None,
                    _float(j.limit.upper) if j.limit else None,
                    _float(j.limit.effort) if j.limit else None,
                    _float(j.limit.velocity) if j.limit else None,
                    _float(j.dynamics.damping) if j.dynamics else None,
                    place.get(j.name),
                    k,
                )
                for k, j in enumerate(moving)
            ),
            key=lambda j: (j.index is None, j.index if j.index is not None else j.urdf_index),
        )
    )
    stiff = declared_stiffness(robot, coulomb, robot.neutral(), 1.0e-3)
    bodies = tuple(f.name for f in robot.model.frames if f.type.name == "BODY")
    suggested = tip or (entry.ee_frame if entry else default_ee_frame(robot.model))
    return ArmReport(
        name,
        str(path),
        robot.nq,
        robot.nv,
        tuple(locked),
        joints,
        bodies,
        suggested,
        tuple(_problems(urdf)),
        stiff,
        coulomb,
        tuple(robot.model.names[1:]),
        posture,
        equivalent,
    )


def list_arms() -> dict[str, ArmEntry]:
    """Every example-robot-data arm that fdi knows by name, with its table row."""
    return dict(ARMS)


def refused_robots() -> dict[str, Refusal]:
    """Every other robot of example-robot-data, with why it is not loaded by name."""
    return dict(REFUSED)
