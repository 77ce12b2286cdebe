"""fdi.Diagnoser, the whole diagnosis in one compiled call: its sensor conversion against
Pinocchio's own wrench action, and its outputs against the separate observers and the
simulator that it composes, sample by sample."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

import fdi
from fdi.config.experiment import load_config
from fdi.core.errors import FdiError
from fdi.model.sensor import SensorConfig, SensorModel

from .conftest import CONFIGS

PANDA = CONFIGS / "panda.yaml"
SENSOR = SensorConfig(
    frame="panda_hand",
    reports="wrench_on_sensor",
    tool_mass=0.7,
    tool_com=np.array([0.01, -0.02, 0.06]),
    tare=np.array([1.5, -0.5, 2.0, 0.05, -0.02, 0.01]),
)


@pytest.fixture(scope="module")
def panda_run():
    """A short faulty Panda run of the shipped config: the bias at 0.2 s."""
    cfg = load_config(PANDA, ["simulation.horizon=0.45", "fault.onset=0.2"])
    return cfg, fdi.simulate(cfg, "accommodated").series


def _reference_wrench(robot: fdi.Robot, cfg: SensorConfig, q: np.ndarray, reading: np.ndarray):
    """The task force by Pinocchio's force action, a convention fdi did not write: the
    reading in S, less the tool's weight at its centre of mass, moved to the end
    effector's origin in world-aligned axes."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    S = data.oMf[model.getFrameId(cfg.frame)]
    E = data.oMf[robot.frame_id]
    sign = -1.0 if cfg.reports == "wrench_on_sensor" else 1.0
    w = pin.Force(sign * (reading - cfg.tare))
    hold = -cfg.tool_mass * (S.rotation.T @ model.gravity.linear)  # in S, at the com
    w = w - pin.SE3(np.eye(3), cfg.tool_com).act(pin.Force(hold, np.zeros(3)))
    world_at_E = pin.SE3(S.rotation, S.translation - E.translation)
    return world_at_E.act(w).vector[list(robot.rows)]


def _reading(robot: fdi.Robot, cfg: SensorConfig, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    return SensorModel(robot, cfg).to_reading(q, f)


def test_sensor_kernel_matches_pinocchios_force_action():
    robot = fdi.load_robot("panda", ee_frame="panda_hand_tcp", task="xyzrpy")
    model = SensorModel(robot, SENSOR)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = pin.randomConfiguration(robot.model)
        reading = rng.normal(0.0, 20.0, 6)
        want = _reference_wrench(robot, SENSOR, q, reading)
        np.testing.assert_allclose(model.to_task(q, reading), want, rtol=0.0, atol=1e-11)
        # to_reading runs it backwards, with no moment about the end effector outside the
        # task: here the task holds the whole wrench, so the round trip is exact
        back = model.to_reading(q, want)
        np.testing.assert_allclose(back, reading, rtol=0.0, atol=1e-11)


def _separate(cfg, robot, s, readings):
    """The sensor model, the momentum observer and the PI observer, one after the other,
    as fdi.diagnose composes them."""
    sensor = SensorModel(robot, SENSOR)
    contact = fdi.ContactObserver(robot, cfg.momentum, cfg.simulation.dt, cfg.observer.stream)
    obs = fdi.FaultObserver(robot, cfg.observer)
    obs.check_declarations = False
    out = []
    for k in range(len(s["t"])):
        q, v, tau = s["q"][k], s["v_measured"][k], s["tau"][k - 1] if k else None
        f = sensor.to_task(q, readings[k])
        c = contact.update(s["t"][k], q, v, tau, f)
        e = obs.update(s["t"][k], q, v, tau, f, may_adapt=c.may_adapt)
        out.append((f, e, c))
    return out, contact, obs


def test_diagnoser_equals_the_separate_observers_sample_by_sample(panda_run):
    cfg, s = panda_run
    robot = cfg.robot.build()
    readings = [_reading(robot, SENSOR, q, f) for q, f in zip(s["q"], s["f_measured"], strict=True)]
    sep, contact, _ = _separate(cfg, robot, s, readings)
    d = fdi.Diagnoser(robot, cfg.observer, SENSOR, cfg.momentum, cfg.accommodation)
    seen = set()
    for k in range(len(s["t"])):
        tau = s["tau"][k - 1] if k else None
        got = d.update(s["t"][k], s["q"][k], s["v_measured"][k], tau, readings[k])
        f, e, c = sep[k]
        np.testing.assert_allclose(got.f, f, rtol=0.0, atol=1e-10)
        np.testing.assert_allclose(got.w, e.w, rtol=0.0, atol=1e-9)
        assert got.residual == pytest.approx(e.residual, rel=1e-9, abs=1e-15)
        assert (got.alarm, got.detection_time) == (e.alarm, e.detection_time)
        assert (got.diagnosis, got.valid) == (c.held, e.valid)
        assert got.momentum_ratio == pytest.approx(c.ratio, rel=1e-9, abs=1e-12)
        seen.add(got.diagnosis)
    assert got.alarm and "sensor_fault" in seen
    assert d.outcome().summary_fields() == contact.outcome().summary_fields()
    assert d.declarations() == contact.declarations()


def test_corrected_force_is_the_simulators(panda_run):
    """Replayed, the closed loop's samples give the force the simulator's controller used:
    the measured force less the estimate, once the sensor fault was confirmed."""
    cfg, s = panda_run
    robot = cfg.robot.build()
    d = fdi.Diagnoser(robot, cfg.observer, None, cfg.momentum, cfg.accommodation)
    for k in range(len(s["t"])):
        tau = s["tau"][k - 1] if k else None
        got = d.update(s["t"][k], s["q"][k], s["v_measured"][k], tau, s["f_measured"][k])
        np.testing.assert_allclose(got.w, s["w"][k], rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(
            got.corrected, s["f_measured"][k] - s["w_used"][k], rtol=0.0, atol=1e-12
        )
        assert got.accommodated == bool(s["accommodating"][k])
    assert got.accommodated and np.any(got.corrected != got.f)


def test_acknowledged_diagnoser_detects_again_and_keeps_accommodating(panda_run):
    cfg, s = panda_run
    d = fdi.Diagnoser(cfg.robot.build(), cfg.observer, None, cfg.momentum, cfg.accommodation)
    ack = None
    for k in range(len(s["t"])):
        tau = s["tau"][k - 1] if k else None
        got = d.update(s["t"][k], s["q"][k], s["v_measured"][k], tau, s["f_measured"][k])
        if ack is None and got.accommodated and s["t"][k] >= 0.3:
            d.acknowledge()
            assert not d.alarm
            ack = k
        elif ack is not None:
            assert got.alarm and got.accommodated and got.diagnosis == "sensor_fault"
    assert ack is not None and got.detection_time == pytest.approx(s["t"][ack + 1], abs=1e-12)


def test_diagnoser_from_config_and_its_errors(tmp_path):
    d = fdi.Diagnoser.from_config(PANDA)
    assert d.contact is not None and d.sensor.in_task and d.m == 3
    q = d.robot.neutral()
    with pytest.raises(FdiError) as err:
        d.update(0.0, q, np.zeros(7), None, np.zeros(6))
    assert str(err.value) == "update: reading has shape (6,), expected (3,)"
    assert d.step(0.0, q, np.zeros(7), None, np.zeros(3))
    assert not d.step(0.001, q, np.zeros(7), np.zeros(7), np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(FdiError) as err:
        d.step(0.001, q, np.zeros(7), np.zeros(7), np.zeros(3))
    assert "is not after the previous sample's" in str(err.value)
    data = yaml.safe_load((CONFIGS / "reyes_kelly.yaml").read_text())
    data["momentum_observer"] = {"enabled": False}
    data["robot"]["source"] = str(CONFIGS.parent / "robots" / "reyes_kelly.urdf")
    (tmp_path / "paper.yaml").write_text(yaml.safe_dump(data))
    paper = fdi.Diagnoser.from_config(tmp_path / "paper.yaml")
    assert paper.contact is None and paper.diagnosis == "none"


def test_the_users_own_loop_runs_the_papers_scheme():
    """examples/loop_1khz.py: a plant written there (not fdi's), Diagnoser and
    ImpedanceController from the shipped config alone. It reproduces the simulator's
    accommodated run: the same detection and diagnosis, and the estimate and the impedance
    error within what its three dropped readings change (0.1 N, 0.5 mm)."""
    import importlib.util

    path = CONFIGS.parent / "examples" / "loop_1khz.py"
    spec = importlib.util.spec_from_file_location("loop_1khz", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    got = example.main(["--seconds", "2.3", "--no-pace"])
    cfg = load_config(CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=2.299"])
    s = fdi.simulate(cfg, "accommodated").series
    k_det = int(np.argmax(s["alarm"]))
    assert got["detection_time"] == pytest.approx(s["t"][k_det], abs=1e-9)
    assert got["diagnosis"] == "sensor_fault" and got["accommodated"] and got["sensor_ok"]
    np.testing.assert_allclose(got["w"], s["w"][-1], rtol=0.0, atol=0.1)
    assert got["error_final"] == pytest.approx(np.linalg.norm(s["task_error"][-1]), abs=5e-4)


def test_impedance_controller_from_config_gives_the_simulators_torque(panda_run):
    """Panda (n = 7 > m = 3: the null space too), fed the closed loop's samples and the
    force its controller used: the same torque, sample by sample."""
    cfg, s = panda_run
    ctrl = fdi.ImpedanceController.from_config(PANDA)
    assert ctrl.dt == cfg.simulation.dt
    np.testing.assert_array_equal(ctrl.posture, cfg.simulation.q0)
    for k in range(len(s["t"])):
        f = s["f_measured"][k] - s["w_used"][k]
        tau = ctrl.update(s["t"][k], s["q"][k], s["v_measured"][k], f)
        np.testing.assert_allclose(tau, s["tau"][k], rtol=0.0, atol=1e-9)
    with pytest.raises(FdiError) as err:
        ctrl.update(1.0, s["q"][0], s["v"][0], np.zeros(2))
    assert str(err.value) == (
        "ImpedanceController.update: f has shape (2,) and dtype float64, expected (3,) real numbers"
    )


def _bad_terms(T):
    """A caller's mistakes with the terms, each with the line it gets."""
    yield (
        {"M": T.M},
        "terms is a dict, expected fdi's Terms (robot.terms(q, v), or a Diagnoser's terms)",
    )
    yield T._replace(J=T.J[:, :2].copy()), f"terms.J has shape (3, 2), expected (3, {T.M.shape[0]})"
    yield (
        T._replace(M=T.M.astype(np.float32)),
        "terms.M is a float32 array of shape (7, 7), expected a float64 array of shape (7, 7)",
    )
    ro = T.bias.copy()
    ro.setflags(write=False)
    yield (
        T._replace(bias=ro),
        (
            "terms.bias is a read-only or strided view, expected a writable C-contiguous array "
            "(np.ascontiguousarray(x).copy())"
        ),
    )


def test_a_callers_terms_are_checked_before_a_compiled_step_reads_them():
    # the entry points unbox without checking types and index without bounds: a wrong
    # record would be read as a right one; each gets one line naming the field instead
    cfg = load_config(PANDA)
    robot = cfg.robot.build()
    ctrl = fdi.ImpedanceController.from_config(PANDA)
    obs = fdi.FaultObserver(robot, cfg.observer)
    contact = fdi.ContactObserver(robot, cfg.momentum, cfg.simulation.dt, cfg.observer.stream)
    q, v, f = cfg.simulation.q0, np.zeros(7), np.zeros(3)
    T = robot.terms(q, v, joints=True)
    calls = {
        "ImpedanceController.update": lambda terms: ctrl.update(0.0, q, v, f, terms=terms),
        "FaultObserver.update": lambda terms: obs.update(0.0, q, v, None, f, terms=terms),
        "ContactObserver.update": lambda terms: contact.update(0.0, q, v, None, f, terms=terms),
    }
    for who, call in calls.items():
        for terms, line in _bad_terms(T):
            with pytest.raises(FdiError) as e:
                call(terms)
            assert str(e.value) == f"{who}: {line}"
    # the contact diagnosis reads each link's Jacobian: terms without them are refused
    with pytest.raises(FdiError) as e:
        contact.update(0.001, q, v, None, f, terms=robot.terms(q, v))
    assert str(e.value) == (
        "ContactObserver.update: terms.Jj has shape (0, 6, 7), expected (7, 6, 7) "
        "(robot.terms(q, v, joints=True))"
    )
    # robot.terms' own, and the same object again (checked once), are taken
    tau = ctrl.update(0.002, q, v, f, terms=T).copy()
    assert np.array_equal(ctrl.update(0.002, q, v, f, terms=T), tau)
    assert obs.update(0.002, q, v, None, f, terms=T).valid
    assert contact.update(0.002, q, v, None, f, terms=T).valid


def test_a_live_loop_compiles_and_loads_nothing_after_construction(monkeypatch):
    """Every kernel the update of a Diagnoser, an ImpedanceController and the observers
    alone calls is compiled (or loaded) when they are built, so the first period of a live
    loop waits for none: valid samples, an invalid one, and a bias the observer detects."""
    import fdi.core.jit as jit

    config = CONFIGS / "reyes_kelly.yaml"
    diagnoser = fdi.Diagnoser.from_config(config)
    controller = fdi.ImpedanceController.from_config(config)
    alone = fdi.FaultObserver.from_config(config), fdi.ContactObserver.from_config(config)
    mine = fdi.FaultObserver.from_config(config)
    robot = diagnoser.robot
    compiled = []
    compile_ = jit._Kernel.compile

    def spy(self, sig):
        compiled.append(self.py_func.__qualname__)
        return compile_(self, sig)

    monkeypatch.setattr(jit._Kernel, "compile", spy)
    q = robot.integrate(robot.neutral(), np.array([-0.5, 1.5]))
    v, tau = np.zeros(robot.nv), None
    for k in range(40):
        reading = np.full(robot.m, np.nan) if k == 5 else np.full(robot.m, 30.0 * (k >= 20))
        d = diagnoser.update(k * 1e-3, q, v, tau, reading)
        for observer in alone:
            observer.update(k * 1e-3, q, v, tau, reading)
        mine.update(k * 1e-3, q, v, tau, reading, terms=diagnoser.terms)  # a caller's terms
        if d.valid:
            tau = controller.update(k * 1e-3, q, v, d.corrected, d.corrected_feedforward).copy()
    assert d.detection_time is not None and compiled == []
