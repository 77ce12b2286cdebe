"""How an arm is built: ``load_robot`` from a URDF path, an example-robot-data name or a
config, and ``RobotSpec``, the robot section of a config as a record. Pinocchio models
are cached per source (campaigns build the same arm many times), and each Robot gets its
own copy.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError, FdiError, ModelError
from ..core.frozen import record
from .robot import Robot, default_ee_frame
from .robot_data import arm_entry, robot_data_dir
from .urdf import build_urdf, check_physical, lock_joints

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["ConfigSections", "RobotSpec", "chain_joints", "load_robot", "load_sections"]


def _is_path(source: str) -> bool:
    """A URDF path, not an example-robot-data name."""
    return source.endswith(".urdf") or os.sep in source or "/" in source


@functools.lru_cache(maxsize=64)
def _model(
    source: str, locked_joints: tuple[str, ...] | None, gravity: tuple[float, ...] | None
) -> tuple[pin.Model, str, str | None]:
    """The Pinocchio model of an arm (locked, gravity set, checked), its name and the arm
    table's end-effector frame; cached: campaigns build the same arm many times."""
    entry = None
    if _is_path(source):
        model = build_urdf(Path(source))
        name = Path(source).stem
    else:
        entry = arm_entry(source)
        model = build_urdf(robot_data_dir() / entry.urdf)
        name = source
    if locked_joints is None:
        locked_joints = entry.locked_joints if entry else ()
    model = lock_joints(model, locked_joints)
    if gravity is not None:
        model.gravity.linear = np.array(gravity, dtype=float)
    check_physical(model)
    return model, name, entry.ee_frame if entry is not None else None


def load_robot(
    source: str | os.PathLike[str],
    *,
    ee_frame: str | None = None,
    task: str = "xyz",
    locked_joints: Sequence[str] | None = None,
    gravity: Sequence[float] | None = None,
    viscous_friction: Sequence[float] | float | None = None,
    base: str | None = None,
) -> Robot:
    """Load an arm from a URDF path, an example-robot-data name or a YAML config.

    source: ``robots/reyes_kelly.urdf``, ``"panda"``, or ``configs/reyes_kelly.yaml`` (the
        config's robot section then sets everything, and every keyword is refused).
    ee_frame: end-effector frame; default: the table's choice for example-robot-data arms,
        else the last body frame of the URDF.
    task: task axes, such as ``"xy"`` or ``"xyz"`` (see ``parse_task``).
    locked_joints: joints fixed at their neutral value; default: the table's choice
        (Panda's fingers) for example-robot-data arms, else none.
    gravity: gravity vector in the world frame [m/s^2]; default (0, 0, -9.81).
    viscous_friction: diagonal of F [N m s/rad], scalar or (nv,); default: URDF damping.
    base: a frame of a whole robot (a torso, an arm mount): only the chain of joints from
        it to ee_frame moves, every other joint is locked at its neutral value (what a
        humanoid's or a mobile manipulator's arm needs; ``chain_joints``).
    """
    text = os.fspath(source)
    if text.endswith((".yaml", ".yml")):
        given = {
            k: v
            for k, v in (
                ("ee_frame", ee_frame),
                ("task", None if task == "xyz" else task),
                ("locked_joints", locked_joints),
                ("gravity", gravity),
                ("viscous_friction", viscous_friction),
                ("base", base),
            )
            if v is not None
        }
        if given:
            raise ModelError(
                f"load_robot: {', '.join(given)} given with the config {text!r}, whose robot "
                "section sets every setting of the arm; edit the section, or load the URDF"
            )
        return RobotSpec.from_config(text).build()
    if gravity is not None:
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ModelError(f"gravity: got {gravity!r}, expected 3 finite numbers [m/s^2]")
        gravity = tuple(float(x) for x in g)
    locked = None if locked_joints is None else tuple(locked_joints)
    if base is None and not _is_path(text):
        base = arm_entry(text).base  # an arm of a whole robot, by name: the table's chain
    if base is not None:
        whole, _, table_frame = _model(text, (), gravity)
        ee_frame = ee_frame or table_frame or default_ee_frame(whole)
        chain = chain_joints(whole, base, ee_frame)
        others = [n for n in whole.names[1:] if n not in chain]
        locked = tuple(sorted(set(others) | set(locked or ())))
    cached, name, table_frame = _model(text, locked, gravity)
    if ee_frame is None:
        ee_frame = table_frame or default_ee_frame(cached)
    # each Robot its own model: a frame added to one (robot.model.addFrame) must not grow
    # the model under another Robot's pin.Data, which Pinocchio would then write past
    return Robot(cached.copy(), ee_frame, task, viscous_friction, name)


def chain_joints(model: pin.Model, base: str, tip: str) -> list[str]:
    """The joints that move ``tip`` relative to ``base`` (both frames of ``model``), from
    the base out: the path of the kinematic tree between them."""
    for name, what in ((base, "base"), (tip, "ee_frame")):
        if not model.existFrame(name):
            bodies = ", ".join(f.name for f in model.frames if f.type == pin.FrameType.BODY)
            raise ModelError(f"{what}: no frame {name!r} in the model; body frames are: {bodies}")
    stop = model.frames[model.getFrameId(base)].parentJoint
    j = model.frames[model.getFrameId(tip)].parentJoint
    path = []
    while j != stop:
        if j == 0:
            raise ModelError(
                f"base: frame {base!r} is not between the root and ee_frame {tip!r}; the chain "
                "runs from a frame that carries the tip (a torso, an arm mount) to the tip"
            )
        path.append(model.names[j])
        j = model.parents[j]
    if not path:
        raise ModelError(f"base: no joint moves {tip!r} relative to {base!r}")
    return path[::-1]


@record
class RobotSpec:
    """How to build the arm; see ``load_robot``. gravity: world frame [m/s^2];
    viscous_friction: None for the URDF's joint damping, else the diagonal of F; base:
    the frame the arm's chain starts from on a whole robot (None: the URDF's root)."""

    source: str
    ee_frame: str | None = None
    task: str = "xyz"
    locked_joints: tuple[str, ...] | None = None
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    viscous_friction: tuple[float, ...] | float | None = None
    base: str | None = None

    @property
    def files(self) -> tuple[Path, ...]:
        """The files this spec reads: its URDF when the source is a path."""
        return (Path(self.source),) if _is_path(self.source) else ()

    def build(self) -> Robot:
        """The arm; a viscous friction of the wrong size is a ModelError."""
        return load_robot(
            self.source,
            ee_frame=self.ee_frame,
            task=self.task,
            locked_joints=self.locked_joints,
            gravity=self.gravity,
            viscous_friction=self.viscous_friction,
            base=self.base,
        )

    @classmethod
    def parse(cls, sec: Section) -> RobotSpec:
        """The ``robot`` section of a config (relative paths resolved against its folder)."""
        source = sec.string("source")
        if not source:
            raise ConfigError(
                f"{sec.key('source')}: got {source!r}, expected a URDF path or an "
                "example-robot-data name"
            )
        if (source.endswith(".urdf") or "/" in source) and not os.path.isabs(source) and sec.base:
            # normpath, not resolve: resolving follows symlinks, and a loop raises there
            source = os.path.normpath(sec.base / source)
        locked = sec.strings("locked_joints") if sec.has("locked_joints") else None
        gravity = sec.vector("gravity", 3, [0.0, 0.0, -9.81], broadcast=False)
        viscous = sec.raw("viscous_friction", "urdf")
        friction: tuple[float, ...] | float | None = None
        if viscous != "urdf":
            from ..core.schema import number

            key = sec.key("viscous_friction")
            if isinstance(viscous, list):
                friction = tuple(
                    number(x, f"{key}[{i}]", nonneg=True) for i, x in enumerate(viscous)
                )
            else:
                friction = number(viscous, key, nonneg=True)
        spec = cls(
            source,
            sec.string("ee_frame", None),
            sec.string("task", "xyz") or "xyz",
            locked,
            (float(gravity[0]), float(gravity[1]), float(gravity[2])),
            friction,
            sec.string("base", None),
        )
        sec.done()
        return spec

    @classmethod
    def from_config(cls, path: str | os.PathLike[str]) -> RobotSpec:
        """The robot section of a YAML config file."""
        from ..core.schema import Section
        from ..io.yaml import read_yaml_file  # YAML only when a config is read

        p = Path(path)
        data = read_yaml_file(p)
        if not isinstance(data, dict):
            raise ConfigError(f"{p}: got {type(data).__name__}, expected a mapping of sections")
        top = Section(data, "", p.parent.resolve())
        try:
            return cls.parse(top.section("robot"))
        except FdiError as exc:
            raise ConfigError(f"{p}: {exc}") from None

    def build_checked(self) -> Robot:
        """``build``, its errors as config errors naming the section."""
        try:
            return self.build()
        except FdiError as exc:
            raise ConfigError(f"robot: {exc}") from None


class ConfigSections(NamedTuple):
    """A config file read for one of its parts: its top-level sections (``top``, the
    robot section already read), the arm's spec and the arm built from it."""

    top: Section
    spec: RobotSpec
    robot: Robot


def load_sections(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> ConfigSections:
    """A config file's sections with its arm built: what each part's ``from_config``
    starts from (``key.path=value`` overrides applied first)."""
    from ..core.schema import Section
    from ..io.yaml import read_mapping_file  # YAML only when a config is read

    p = Path(path)
    top = Section(read_mapping_file(p, overrides), "", p.parent.resolve())
    spec = RobotSpec.parse(top.section("robot"))
    return ConfigSections(top, spec, spec.build_checked())
