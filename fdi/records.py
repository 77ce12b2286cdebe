"""The vocabulary of fdi: frozen, typed parameter records, below every other module.

Every record is a ``fdi._record.record``: frozen, compared and hashed by value, read-only
after pickling. The kinds a record holds (faults, thresholds, ...) are imported for type
checking only, so at run time this module imports only numpy: the numerical core never
sees YAML.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._record import frozen_array, record

if TYPE_CHECKING:
    from .contact import Contact
    from .faults import Fault
    from .interaction import Interaction
    from .momentum import MomentumConfig
    from .potentials import Potential
    from .projection import Projection
    from .robot_spec import RobotSpec
    from .thresholds import Threshold
    from .trajectory import Trajectory

__all__ = [
    "AccommodationConfig",
    "AlarmPolicy",
    "Config",
    "ControllerConfig",
    "GainDesign",
    "ObserverConfig",
    "OutputConfig",
    "PlantConfig",
    "SimulationConfig",
    "StreamPolicy",
    "Uncertainty",
    "frozen_array",
    "record",
]


@record
class PlantConfig:
    """The true arm: the nominal model plus what the nominal model does not know.

    coulomb_positive, coulomb_negative: Coulomb friction magnitude for v > 0 and v < 0,
        (n,) [N m]; the torque opposes motion: -f_C tanh(v / coulomb_velocity).
    coulomb_velocity: regularisation speed of sign(v) [rad/s].
    mass_scale: every link's mass and inertia multiplied by this (parameter error).
    force_noise_std: white noise on the force sensor, (m,) [N].
    velocity_noise_std: white noise on the measured joint velocity, (n,) [rad/s].
    substeps: RK4 substeps per control period; 0 for 'auto' (from ``fdi.plant.stiffness``
        at the initial posture).
    """

    coulomb_positive: np.ndarray  # (n,)
    coulomb_negative: np.ndarray  # (n,)
    coulomb_velocity: float
    mass_scale: float
    force_noise_std: np.ndarray  # (m,)
    velocity_noise_std: np.ndarray  # (n,)
    substeps: int


@record
class ControllerConfig:
    """Impedance control, Eqs. (5)-(11).

    Md, Bd, Kd: target impedance [kg], [N s/m], [N/m], (m, m); Kp, Kv: PD gains on the
    impedance error [N/m], [N s/m], diagonal (m, m). potential: U_p of Eq. (10).
    sigma_min: smallest singular value of J under which damping starts and the singular
    flag is raised [m]; damping_max: the damping at sigma = 0 [m]. null_stiffness,
    null_damping: joint posture and damping gains of the null-space term [1/s^2], [1/s].
    torque_limit: |tau| bound, (n,) [N m], or None.
    """

    Md: np.ndarray  # (m, m)
    Bd: np.ndarray  # (m, m)
    Kd: np.ndarray  # (m, m)
    Kp: np.ndarray  # (m, m)
    Kv: np.ndarray  # (m, m)
    potential: Potential
    sigma_min: float
    damping_max: float
    null_stiffness: float
    null_damping: float
    torque_limit: np.ndarray | None  # (n,)


@record
class Uncertainty:
    """What the observer is told about what its model and sensors do not know (the eta-bar
    of Eq. 4), and how fast the person's force can change.

    torque_bound: unknown joint torques, (n,) [N m]; force_bound: force-sensor noise
    amplitude, (m,) [N]; mass_error: relative mass and inertia error (< 1); force_rate: the
    largest rate of change of the interaction force, (m,) [N/s]; velocity_noise: the
    amplitude of the joint-velocity noise, (n,) [rad/s] (docs/paper.md, "The sampled-data
    bound").
    """

    torque_bound: np.ndarray  # (n,)
    force_bound: np.ndarray  # (m,)
    mass_error: float
    force_rate: np.ndarray  # (m,)
    velocity_noise: np.ndarray  # (n,)


@record
class AlarmPolicy:
    """When the detection test becomes an alarm. persistence: samples in a row over the
    threshold before the alarm latches (1: the first crossing)."""

    persistence: int = 1


@record
class StreamPolicy:
    """How the streaming observer treats a real sensor's samples (fdi.FaultObserver).

    max_gap: a period longer than this [s] (dropped samples, a paused loop) is not
    integrated: the observer re-synchronises on the next sample, keeping its estimate and
    alarm; invalid_limit: this many non-finite samples in a row lower the sensor-health
    flag, until ``acknowledge`` or ``reset``.
    """

    max_gap: float = 0.01
    invalid_limit: int = 10


@record
class GainDesign:
    """How Lambda and Gamma were designed (``fdi.gains``), so that a run from another
    posture designs them again there. None: the config gives that matrix itself.

    lambda_minimum: the smallest lambda_i [1/s]; time_constant: of the fault estimate
    [s]; regularization: rho of design_gamma.
    """

    lambda_minimum: float | None = None
    time_constant: float | None = None
    regularization: float = 0.05


@record
class ObserverConfig:
    """The PI fault observer, Eqs. (13), (16)-(18).

    Lambda: diagonal of Lambda, (2n,) [1/s]; Gamma: learning rate, (m, m).
    dead_zone: the threshold epsilon(t) of Eq. (18); detection: the alarm's threshold.
    gate: 'detection' (w adapts only after the alarm latched) or 'none' (the paper's).
    projection: the compact fault set U of Eq. (13).
    isolation: |w_i| above this [N] after the alarm marks axis i faulty.
    detection_start: the alarm is armed from this time on [s] (the paper's T).
    force_hold: how the force reading is taken over a period: 'zero_order' (the reading at
    the period's start) or 'first_order' (the mean of the readings at its two ends).
    stream: gaps and invalid samples of a real sensor (the simulator's samples have none).
    """

    Lambda: np.ndarray  # (2n,)
    Gamma: np.ndarray  # (m, m)
    dead_zone: Threshold
    detection: Threshold
    uncertainty: Uncertainty
    gate: str
    projection: Projection
    isolation: float
    detection_start: float
    force_hold: str
    alarm: AlarmPolicy
    design: GainDesign = GainDesign()
    stream: StreamPolicy = StreamPolicy()


@record
class AccommodationConfig:
    """Section 4.3: activation 'after_detection' or 'always'; correct_feedforward also
    subtracts w from the J^T f term of Eq. (9). settle_window [s] > 0: accommodate only with
    an estimate that moved less than settle_tolerance [N] over the last window, frozen there
    (0: accommodate with w as it is)."""

    activation: str
    correct_feedforward: bool
    settle_window: float = 0.0
    settle_tolerance: float = 0.0


@record
class SimulationConfig:
    """dt: control period [s]; horizon [s]; seed of every random draw; q0 (nq,), v0 (n,)."""

    dt: float
    horizon: float
    seed: int
    q0: np.ndarray  # (nq,)
    v0: np.ndarray  # (n,)

    @property
    def steps(self) -> int:
        """Samples of a run: t = 0, dt, ..., horizon."""
        return round(self.horizon / self.dt) + 1


@record
class OutputConfig:
    """dir: default output folder (None: runs/<config name>); plots: write the figures."""

    dir: str | None = None
    plots: bool = True


@record
class Config:
    """A whole experiment. name: the config file's stem; path: the file it came from."""

    name: str
    path: str | None
    robot: RobotSpec
    plant: PlantConfig
    controller: ControllerConfig
    observer: ObserverConfig
    accommodation: AccommodationConfig
    interaction: Interaction
    trajectory: Trajectory
    fault: Fault
    simulation: SimulationConfig
    output: OutputConfig
    n: int
    m: int
    contact: Contact | None = None  # a person touching the arm away from the sensor
    momentum: MomentumConfig | None = None  # the momentum observer and the contact diagnosis
