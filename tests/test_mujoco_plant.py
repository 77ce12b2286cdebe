"""MuJoCo as the plant (``plant.engine: mujoco``): the MJCF fdi writes is the URDF's arm,
MuJoCo's F/T sensor converts to fdi's force through the sensor model, the forces are
applied where they act, and a run on MuJoCo diagnoses as one on fdi's own plant."""

from __future__ import annotations

import json
import sys

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.config.experiment import load_config
from fdi.core.errors import ConfigError
from fdi.sim.mujoco_engine import mujoco_plant
from fdi.sim.setup import build_run
from fdi.world.mujoco_model import import_mujoco, mjcf, model_agreement
from fdi.world.pinocchio_plant import Plant

from .conftest import CONFIGS, assert_close

pytest.importorskip("mujoco")

REAL, PANDA = CONFIGS / "reyes_kelly.yaml", CONFIGS / "panda.yaml"
FRICTIONLESS = ["plant.coulomb.positive=[0, 0]", "plant.coulomb.negative=[0, 0]"]


@pytest.mark.parametrize("path", [REAL, PANDA], ids=["reyes_kelly", "panda"])
def test_the_mjcf_is_the_urdfs_arm_at_random_states(path):
    robot = load_config(path).robot.build()
    n = robot.nv
    xml = mjcf(robot, timestep=1e-3, frictionloss=np.zeros(n), armature=np.zeros(n), limits=True)
    a = model_agreement(robot, xml, states=10, seed=3)
    assert a.states == 10
    assert max(a.mass, a.gravity, a.coriolis) < 1e-10, a


def _setup(path, overrides, scenario="healthy"):
    cfg = load_config(path, [*overrides, "plant.engine=mujoco"])
    setup = build_run(cfg, scenario)
    return setup, mujoco_plant(setup)


@pytest.mark.parametrize(
    ("path", "force"),
    [(REAL, [5.0, -3.0]), (PANDA, [12.0, -8.0, 6.0])],
    ids=["reyes_kelly", "panda"],
)
def test_mujocos_sensor_reads_the_persons_force_through_the_sensor_model(path, force):
    # MuJoCo reports the wrench the arm exerts on the sensor's body in the site's frame
    # (wrench_by_arm); converted, it is f_ext in the task axes, at any posture
    amp = "[" + ", ".join(f"{f:g}" for f in force) + "]"
    setup, plant = _setup(path, [f"interaction={{kind: constant, amplitude: {amp}}}"])
    robot = setup.robot
    rng = np.random.default_rng(7)
    out = np.zeros(robot.m)
    for _ in range(3):
        plant.set_state(pin.randomConfiguration(robot.model), rng.standard_normal(robot.nv))
        plant.sense(0.5, out)
        assert_close(out, force, rtol=0, atol=1e-9)


def test_the_persons_and_a_contacts_forces_act_as_their_jacobians_say():
    # MuJoCo's acceleration under the applied forces is Pinocchio's aba under
    # tau - J^T f_ext + J_c^T f_c (no friction: the friction loss would act at rest)
    contact = [
        "contact.link=link1",
        "contact.point=[0.1, 0.02, 0.0]",
        "contact.force.kind=constant",
        "contact.force.amplitude=[3.0, -4.0, 1.0]",
        "contact.onset=0.0",
    ]
    over = [*FRICTIONLESS, "interaction={kind: constant, amplitude: [5, -3]}", *contact]
    setup, plant = _setup(REAL, over)
    robot = setup.plant_robot
    ref = Plant(robot, setup.run.plant)
    q, v, tau = np.array([0.4, -0.9]), np.array([0.3, -0.2]), np.array([1.5, -0.7])
    d = plant.data
    plant.set_state(q, v)
    d.qfrc_applied[:] = tau
    plant.sense(0.5, np.zeros(2))  # applies the forces at t and runs MuJoCo's forward
    f = np.array([5.0, -3.0])
    total = tau - robot.jacobian(q).T @ f - robot.damping * v
    total += ref.contact_torque(q, np.array([3.0, -4.0, 1.0]))
    assert_close(d.qacc, robot.forward_dynamics(q, v, total), rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("path", "integrator"),
    [(PANDA, "rk4"), (PANDA, "semi_implicit"), (REAL, "rk4")],
    ids=["panda-rk4", "panda-euler", "reyes_kelly-rk4"],
)
def test_a_period_after_the_sensors_read_is_mujocos_own_step_bit_for_bit(path, integrator):
    # the period after sense() runs only MuJoCo's acceleration stage again: the same
    # states as mj_step from scratch, on two plants fed the same torques, with the
    # friction loss and the person's force acting (constraints and xfrc_applied)
    over = [f"plant.integrator={integrator}", "plant.substeps=1"]
    (_, a), (setup, b) = _setup(path, over, "fault"), _setup(path, over, "fault")
    mj = import_mujoco()
    rng = np.random.default_rng(11)
    f, dt = np.zeros(setup.robot.m), setup.cfg.simulation.dt
    for k in range(200):
        t, tau = k * dt, 5.0 * rng.standard_normal(setup.robot.nv)
        a.sense(t, f)
        b.sense(t, f)
        assert a.step(t, tau, dt)
        b.data.qfrc_applied[:] = tau  # what step() sets, then MuJoCo's whole step
        mj.mj_step(b.model, b.data)
        assert np.array_equal(a.data.qpos, b.data.qpos), k
        assert np.array_equal(a.data.qvel, b.data.qvel), k
    assert a.data.nefc > 0  # the friction loss was a constraint throughout


def test_a_run_on_mujoco_diagnoses_as_one_on_fdis_plant():
    # without the friction the two plants model differently, the runs differ only by
    # the integrators (RK4 both) and MuJoCo's sensor: the same detection, the same estimate
    over = [*FRICTIONLESS, "simulation.horizon=2.5"]
    runs = {}
    for engine in ("pinocchio", "mujoco"):
        cfg = load_config(REAL, [*over, f"plant.engine={engine}"])
        runs[engine] = fdi.simulate(cfg, "fault")
    a, m = runs["pinocchio"], runs["mujoco"]
    assert m.summary.engine == "mujoco"
    assert a.summary.detection_time is not None and m.summary.detection_time is not None
    assert abs(m.summary.detection_time - a.summary.detection_time) <= 2.0e-3
    assert m.summary.diagnosis == a.summary.diagnosis == "sensor_fault"
    assert_close(m.series["w"][-1], a.series["w"][-1], rtol=0, atol=0.05)
    assert_close(m.series["q"], a.series["q"], rtol=0, atol=1e-4)
    assert set(m.series) == set(a.series)


def test_the_plant_engine_and_armature_are_checked():
    with pytest.raises(ConfigError) as e:
        load_config(REAL, ["plant.engine=bullet"])
    assert str(e.value) == "plant.engine: got 'bullet', expected one of pinocchio, mujoco"
    with pytest.raises(ConfigError) as e:
        load_config(REAL, ["plant.armature=[0.1, 0]"])
    assert str(e.value) == (
        "plant.armature: got [0.1, 0.0], expected zeros: fdi's own plant has no rotor "
        "inertia (it needs plant.engine: mujoco)"
    )
    cfg = load_config(REAL, ["plant.engine=mujoco"])
    with pytest.raises(ConfigError) as e:
        build_run(cfg, "healthy", engine="reference")
    assert str(e.value) == (
        "engine: reference runs fdi's own plant in Python; plant.engine: mujoco runs the "
        "compiled control step against MuJoCo: use the compiled engine"
    )


def test_armature_slows_the_arm_on_mujoco_only(monkeypatch):
    # a rotor inertia the observer does not know: MuJoCo's M gains it on the diagonal
    setup, plant = _setup(REAL, ["plant.armature=[0.2, 0.1]"])
    mj = import_mujoco()
    M = np.zeros((2, 2))
    mj.mj_forward(plant.model, plant.data)
    mj.mj_fullM(plant.model, plant.data, M)
    q = plant.data.qpos.copy()
    assert_close(M - setup.plant_robot.mass_matrix(q), np.diag([0.2, 0.1]), rtol=0, atol=1e-12)


def test_without_mujoco_the_engine_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(ConfigError) as e:
        import_mujoco()
    assert str(e.value) == (
        "plant.engine: mujoco needs the mujoco package, which is not installed: "
        "pip install 'fdi-cobot[mujoco]'"
    )


def test_fdi_sim_runs_on_mujoco_and_says_so(tmp_path):
    from fdi.cli import sim as cli

    out = tmp_path / "out"
    argv = ["--robot", str(REAL), "--plant", "mujoco", "--out", str(out), "--no-plots"]
    argv += ["--scenario", "fault", "--log", "none", "--set", "simulation.horizon=2.2"]
    assert cli.main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant_engine"] == "mujoco"
    assert summary["coulomb_law"] == "frictionloss"  # MuJoCo's own, unless asked
    assert summary["scenarios"]["fault"]["engine"] == "mujoco"
    assert summary["scenarios"]["fault"]["detection_time"] is not None


def test_a_state_mujoco_resets_fails_the_run_instead(tmp_path, monkeypatch, caplog):
    # MuJoCo resets a blown-up state to the initial one, finite: its warning counters tell;
    # its warning goes to fdi's log, not to stderr and a MUJOCO_LOG.TXT where the user is
    monkeypatch.chdir(tmp_path)
    huge = "interaction={kind: constant, amplitude: 1.0e+30}"
    cfg = load_config(REAL, ["plant.engine=mujoco", huge])
    with pytest.raises(fdi.SimulationError) as e:
        fdi.simulate(cfg, "healthy")
    assert str(e.value).startswith("healthy: the state became non-finite at t = 0.0010 s ")
    assert list(tmp_path.iterdir()) == []
    said = [r.getMessage() for r in caplog.records if "MuJoCo" in r.getMessage()]
    assert said == [
        "fdi: MuJoCo: Nan, Inf or huge value in QACC at DOF 0. The simulation is unstable. "
        "Time = 0.0000."
    ]


SHIPPED = ["kinova", "panda", "reyes_kelly", "reyes_kelly_ideal", "ur5", "z1"]


@pytest.mark.parametrize("friction", ["frictionless", "tanh"])
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_config_diagnoses_alike_on_both_plants(name, friction):
    # the validation, on what only the plant can change: without the Coulomb
    # friction, or with fdi's law on MuJoCo too (plant.coulomb.law: tanh; MuJoCo's own
    # friction loss is another law, docs/model.md), the same detection to 2 ms, the same
    # diagnosis, the estimates within 1 N (they agree to 0.005 N at 10 s)
    base = load_config(CONFIGS / f"{name}.yaml")
    zero = "[" + ", ".join(["0.0"] * base.n) + "]"
    over = [f"simulation.horizon={base.fault.onset + 0.3}"]
    if friction == "frictionless":
        over += [f"plant.coulomb.positive={zero}", f"plant.coulomb.negative={zero}"]
    runs = [
        fdi.simulate(load_config(CONFIGS / f"{name}.yaml", [*over, *e]), "fault")
        for e in (["plant.engine=pinocchio"], ["plant.engine=mujoco", "plant.coulomb.law=tanh"])
    ]
    a, m = (r.summary for r in runs)
    assert a.detection_time is not None and m.detection_time is not None
    assert abs(m.detection_time - a.detection_time) <= 2.0e-3
    assert m.diagnosis == a.diagnosis == "sensor_fault"
    assert m.joint_limit_violations == a.joint_limit_violations == 0
    assert np.linalg.norm(runs[1].series["w"][-1] - runs[0].series["w"][-1]) < 1.0


def test_a_run_on_mujoco_replays_through_fdi_diagnose_bit_for_bit():
    # the log of a MuJoCo run is a log fdi did not simulate: the offline diagnosis of it is
    # the online one, sample for sample
    cfg = load_config(REAL, ["plant.engine=mujoco", "simulation.horizon=2.3"])
    result = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    log = fdi.from_series(robot, result.series, "mujoco")
    d = fdi.diagnose(log, robot, cfg.observer, momentum=cfg.momentum)
    for key in ("w", "residual", "threshold", "alarm", "diagnosis"):
        assert np.array_equal(d.series[key], result.series[key]), key
    assert d.summary["detection_time"] == result.summary.detection_time
