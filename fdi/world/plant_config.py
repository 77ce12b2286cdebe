"""The ``plant`` section: what the true arm is beyond the nominal model (friction, a mass
error, noise, limits), who integrates it and how. Read once, validated strictly, frozen;
``fdi.world.plant`` turns it into the compiled plant's parameters."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..core.bounds import check_mass_scale, check_substeps
from ..core.errors import ConfigError
from ..core.frozen import record
from .mujoco_config import MujocoModelConfig
from .names import COULOMB_LAWS, INTEGRATORS, PLANT_ENGINES

if TYPE_CHECKING:
    from ..core.schema import Section

__all__ = ["PlantConfig"]


@record
class PlantConfig:
    """The true arm: the nominal model plus what the nominal model does not know.

    coulomb_positive, coulomb_negative: Coulomb friction magnitude for v > 0 and v < 0,
        (n,) [N m]; the torque opposes motion: -f_C tanh(v / coulomb_velocity).
    coulomb_velocity: regularisation speed of sign(v) [rad/s].
    coulomb_law: ``tanh`` (the law above; fdi's plant has only it) or ``frictionloss``
        (MuJoCo's friction-loss constraint, the mean of the two magnitudes: MuJoCo's
        default); on MuJoCo, ``tanh`` adds the law above as a passive force
        (``fdi.world.mujoco_friction``), so that both plants feel the same friction.
    mass_scale: every link's mass and inertia multiplied by this (parameter error).
    force_noise_std: white noise on the force sensor, (m,) [N].
    velocity_noise_std: white noise on the measured joint velocity, (n,) [rad/s].
    substeps: the integrator's substeps per control period; 0 for 'auto' (from
        ``fdi.model.stiffness.stiffness`` at the initial posture).
    joint_limits: the URDF's position limits act as stops (``fdi.world.joint_limits``);
        False lets the joints pass them, as before the stops existed.
    engine: who integrates the true arm: ``pinocchio`` (fdi's own plant) or ``mujoco``
        (``fdi.world.mujoco_plant``: MuJoCo's dynamics, friction loss, limits and F/T sensor).
    armature: rotor inertia added to each joint's diagonal of M, (n,) [kg m^2]; MuJoCo
        only (fdi's own plant has none); None is zero.
    integrator: ``rk4`` (classical RK4, four dynamics evaluations a substep) or
        ``semi_implicit`` (semi-implicit Euler: v from the acceleration at the start, q from
        the new v; one evaluation; MuJoCo's ``Euler``).
    mujoco: a user's MJCF, its joint map and collisions (``fdi.world.mujoco_config``).
    """

    coulomb_positive: np.ndarray  # (n,)
    coulomb_negative: np.ndarray  # (n,)
    coulomb_velocity: float
    mass_scale: float
    force_noise_std: np.ndarray  # (m,)
    velocity_noise_std: np.ndarray  # (n,)
    substeps: int
    joint_limits: bool = True
    engine: str = "pinocchio"
    armature: np.ndarray | None = None  # (n,)
    integrator: str = "rk4"
    mujoco: MujocoModelConfig = MujocoModelConfig()
    coulomb_law: str = "tanh"

    @classmethod
    def parse(cls, sec: Section, n: int, m: int) -> PlantConfig:
        """The ``plant`` section for an arm of n joints and m task axes."""
        engine = sec.choice("engine", PLANT_ENGINES, "pinocchio")
        c = sec.section("coulomb", required=False)
        pos = c.vector("positive", n, 0.0, nonneg=True)
        neg = c.vector("negative", n, pos.tolist(), nonneg=True)
        velocity = c.number("velocity", 0.01, positive=True)
        law_given = c.raw("law", None) is not None
        law = c.choice("law", COULOMB_LAWS, "frictionloss" if engine == "mujoco" else "tanh")
        if engine != "mujoco" and law != "tanh":
            raise ConfigError(
                f"{c.key('law')}: got {law!r}, expected tanh: fdi's own plant has no "
                "friction-loss constraint (it is MuJoCo's: plant.engine: mujoco)"
            )
        scale = sec.number("mass_scale", 1.0, positive=True)
        check_mass_scale(scale)
        armature = sec.vector("armature", n, 0.0, nonneg=True)
        plant = cls(
            coulomb_positive=pos,
            coulomb_negative=neg,
            coulomb_velocity=velocity,
            mass_scale=scale,
            force_noise_std=sec.vector("force_noise_std", m, 0.0, nonneg=True),
            velocity_noise_std=sec.vector("velocity_noise_std", n, 0.0, nonneg=True),
            substeps=0
            if sec.raw("substeps", 1) == "auto"
            else sec.integer("substeps", 1, minimum=1),
            joint_limits=sec.boolean("joint_limits", True),
            engine=engine,
            armature=armature,
            integrator=sec.choice("integrator", INTEGRATORS, "rk4"),
            mujoco=MujocoModelConfig.parse(sec, engine),
            coulomb_law=law,
        )
        check_substeps(plant.substeps, sec.key("substeps"))
        if plant.engine != "mujoco" and np.any(armature):
            raise ConfigError(
                f"{sec.key('armature')}: got {armature.tolist()}, expected zeros: "
                "fdi's own plant has no rotor inertia (it needs plant.engine: mujoco)"
            )
        if plant.mujoco.mjcf is not None:
            theirs = {
                "armature": np.any(armature),
                "mass_scale": scale != 1.0,
                "coulomb": np.any(pos) or np.any(neg) or law_given,
            }
            for key, given in theirs.items():
                if given:
                    raise ConfigError(
                        f"{sec.key(key)}: the plant is plant.mjcf's model, whose own "
                        f"inertials and joints hold it; drop plant.{key}"
                        + (" (--set plant.coulomb=null)" if key == "coulomb" else "")
                    )
        c.done()
        sec.done()
        return plant
