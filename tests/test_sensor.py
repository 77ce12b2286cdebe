"""The wrist sensor's reading to the observer's force: rotations, the moment's transfer, the
tool's weight, the tare and the sign convention, against values computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.core.errors import ConfigError, ModelError
from fdi.core.schema import Section
from fdi.model.sensor import SensorConfig, SensorModel

from .conftest import CONFIGS, ROOT, URDF, assert_close

L = 0.45  # link lengths of the paper's arm [m]
OFFSET = 0.05  # the sensor sits this far from the end effector, along its +y [m]


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _arm_with_sensor(task: str) -> fdi.Robot:
    """The paper's arm with a frame 'ft' at ee + OFFSET along ee's y, turned 90 deg about z."""
    robot = fdi.load_robot(URDF, ee_frame="ee", task=task, gravity=[0.0, -9.81, 0.0])
    model = robot.model.copy()
    ee = model.frames[robot.frame_id]
    placement = ee.placement * pin.SE3(_rz(math.pi / 2), np.array([0.0, OFFSET, 0.0]))
    model.addFrame(
        pin.Frame("ft", ee.parentJoint, robot.frame_id, placement, pin.FrameType.OP_FRAME)
    )
    return fdi.Robot(model, "ee", task, robot.damping, robot.name)


Q = np.array([0.3, 0.4])
PHI = 0.7  # theta1 + theta2: the end effector's rotation about z


def _cfg(**kw: object) -> SensorConfig:
    return SensorConfig(frame="ft", **kw)  # type: ignore[arg-type]


def test_force_is_rotated_from_the_sensor_frame_to_the_world():
    robot = _arm_with_sensor("xy")
    f_s = np.array([3.0, -2.0, 0.5, 0.0, 0.0, 0.0])
    got = SensorModel(robot, _cfg()).to_task(Q, f_s)
    want = (_rz(PHI + math.pi / 2) @ f_s[:3])[:2]  # R_WS = Rz(phi) Rz(pi/2)
    assert_close(got, want, rtol=0, atol=1e-12)


def test_moment_is_moved_to_the_end_effector():
    # task 'yy': the world y force and the moment about the world z axis
    robot = _arm_with_sensor("yy")
    f_s = np.array([3.0, -2.0, 0.0, 0.0, 0.0, 0.25])
    got = SensorModel(robot, _cfg()).to_task(Q, f_s)
    F = _rz(PHI + math.pi / 2) @ f_s[:3]
    r = _rz(PHI) @ np.array([0.0, OFFSET, 0.0])  # p_S - p_E in the world
    Mz = f_s[5] + (r[0] * F[1] - r[1] * F[0])
    assert_close(got, [F[1], Mz], rtol=0, atol=1e-12)


def test_tool_weight_and_tare_are_removed_and_the_sign_followed():
    robot = _arm_with_sensor("yy")
    mass, com = 2.0, np.array([0.1, 0.0, 0.0])
    tare = np.array([0.4, -0.3, 0.2, 0.01, -0.02, 0.03])
    g = np.array([0.0, -9.81, 0.0])  # the arm's gravity (configs/reyes_kelly.yaml)
    R = _rz(PHI + math.pi / 2)
    hold = -mass * (R.T @ g)  # the arm holds the tool up, in the sensor frame
    by_arm = np.concatenate([hold, np.cross(com, hold)]) + tare  # a tool at rest, no contact
    for reports, reading in (("wrench_by_arm", by_arm), ("wrench_on_sensor", -by_arm + 2 * tare)):
        cfg = _cfg(reports=reports, tool_mass=mass, tool_com=com, tare=tare)
        assert_close(SensorModel(robot, cfg).to_task(Q, reading), 0.0, rtol=0.0, atol=1e-12)
    # a person's push on top: on_sensor reads the push h, fdi's f_ext is -h
    h = np.array([1.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    cfg = _cfg(reports="wrench_on_sensor", tool_mass=mass, tool_com=com, tare=tare)
    got = SensorModel(robot, cfg).to_task(Q, -by_arm + 2 * tare + h)
    F = R @ -h[:3]
    r = _rz(PHI) @ np.array([0.0, OFFSET, 0.0])
    assert_close(got, [F[1], r[0] * F[1] - r[1] * F[0]], rtol=0.0, atol=1e-12)


def test_task_frame_is_the_identity():
    robot = fdi.load_robot(CONFIGS / "reyes_kelly.yaml")
    model = SensorModel(robot, SensorConfig())
    assert model.columns == ("fx", "fy")
    f = np.array([1.5, -2.5])
    assert np.array_equal(model.to_task(Q, f), f)


def test_sensor_section_errors():
    with pytest.raises(
        ConfigError,
        match=r"^sensor\.reports: missing; a sensor in a URDF frame must say what it reports: "
        r"wrench_on_sensor",
    ):
        SensorConfig.parse(Section({"frame": "ft"}, "sensor"))
    with pytest.raises(ConfigError, match=r"^sensor\.frame: a tool or a tare needs"):
        SensorConfig.parse(Section({"tool": {"mass": 1.0}}, "sensor"))
    with pytest.raises(ConfigError, match=r"sensor\.tool\.mass"):
        SensorConfig.parse(
            Section({"frame": "ft", "reports": "wrench_by_arm", "tool": {"mass": -1.0}}, "sensor")
        )
    robot = fdi.load_robot(CONFIGS / "reyes_kelly.yaml")
    with pytest.raises(ModelError, match=r"^sensor\.frame: no frame 'nope' in the model"):
        SensorModel(robot, SensorConfig(frame="nope", reports="wrench_by_arm"))


def test_sensor_model_from_config_reads_the_robot_and_sensor_sections():
    model = SensorModel.from_config(ROOT / "examples" / "panda_ft.yaml")
    assert model.cfg.frame == "panda_hand" and model.cfg.reports == "wrench_on_sensor"
    assert model.columns == ("fx", "fy", "fz", "tx", "ty", "tz")
    # the hand held still at q: its weight and the tare are all the reading holds
    q = model.robot.neutral()
    data = model.robot.model.createData()
    pin.framesForwardKinematics(model.robot.model, data, q)
    R = data.oMf[model.robot.model.getFrameId("panda_hand")].rotation
    hold = -model.cfg.tool_mass * (R.T @ model.robot.model.gravity.linear)
    moment = np.cross(model.cfg.tool_com, hold)
    reading = -np.concatenate([hold, moment]) + model.cfg.tare  # wrench_on_sensor
    assert_close(model.to_task(q, reading), 0.0, rtol=0.0, atol=1e-12)


def test_to_reading_runs_to_task_backwards_on_a_task_of_forces():
    model = SensorModel.from_config(ROOT / "examples" / "panda_ft.yaml")  # task xyz
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = pin.randomConfiguration(model.robot.model)
        f = rng.normal(0.0, 15.0, 3)
        reading = model.to_reading(q, f)
        assert reading.shape == (6,)
        assert_close(model.to_task(q, reading), f, rtol=0.0, atol=1e-11)
