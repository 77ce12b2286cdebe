"""Setup mistakes named from a log made wrong on purpose: a Panda with a wrist sensor at its
hand (examples/panda_ft.yaml: wrench_on_sensor, a 0.76 kg hand, a tare), moving slowly in
a sine while a person pushes, its readings written as that sensor reports them; then read
with one mistake at a time in the config, or in the log's units."""

from __future__ import annotations

import numpy as np
import pytest

import fdi
from fdi.cli.diagnose import main as diagnose_main
from fdi.config.experiment import load_config
from fdi.logs.schema import total_torque
from fdi.model.sensor import WRENCH

from .conftest import CONFIGS

ROOT = CONFIGS.parent
SENSOR_CONFIG = ROOT / "examples" / "panda_ft.yaml"


@pytest.fixture(scope="module")
def hand_log():
    """3 s of Panda in a slow sine (|v| <= 0.6 rad/s) with a person's push up to 20 N, no
    fault; the log's torque total, its readings the sensor's own."""
    cfg = load_config(
        CONFIGS / "panda.yaml",
        [
            "simulation.horizon=3.0",
            "trajectory={kind: sine, amplitude: [0.08, 0.08, 0.06], frequency: 0.3}",
            "interaction.rate=1.0",
        ],
    )
    robot = cfg.robot.build()
    log = fdi.from_series(robot, fdi.simulate(cfg, "healthy").series, "hand")
    model = fdi.SensorModel(robot, fdi.load_diagnosis_config(SENSOR_CONFIG).sensor)
    reading = np.stack([model.to_reading(q, f) for q, f in zip(log.q, log.wrench, strict=True)])
    return robot, log._replace(wrench=reading, columns=WRENCH)


def _check(robot, log, overrides=(), alarm_time=None):
    setup = fdi.load_diagnosis_config(SENSOR_CONFIG, ["log.torque=total", *overrides])
    return fdi.check_setup(
        setup.robot, setup.observer, setup.sensor, log, setup.momentum, setup.log.torque,
        alarm_time,
    )  # fmt: skip


def test_the_right_setup_agrees_with_the_joints(hand_log):
    robot, log = hand_log
    block = _check(robot, log)
    assert block["ok"] and block["likely_mistake"] is None and block["samples"] >= 300
    assert block["misfit"] < block["resolution"]  # 3.6 N against 3.9 N measured
    assert block["velocity_scale"] == pytest.approx(1.0, abs=0.01)
    assert block["message"].startswith("the reading agrees with the joints: misfit ")


@pytest.mark.parametrize(
    ("override", "mistake", "start"),
    [
        ("sensor.reports=wrench_by_arm", "reports", "sensor.reports: the reading fits the joints "
         "with the opposite sign"),
        ("sensor.frame=panda_link8", "frame", "sensor.frame: the reading fits the joints in "
         "'panda_link8' turned 4"),
        ("sensor.tool.mass=0.0", "tool", "sensor.tool: the reading fits the joints with a tool "
         "of 0."),
        ("sensor.tare=[12.0,-10.0,8.0,0,0,0]", "tare", "sensor.tare: the reading fits the "
         "joints with a tare of ["),
    ],
)  # fmt: skip
def test_each_sensor_mistake_is_named(hand_log, override, mistake, start):
    robot, log = hand_log
    block = _check(robot, log, [override])
    assert not block["ok"] and block["likely_mistake"] == mistake
    assert block["message"].startswith(start), block["message"]
    assert block["checks"][mistake]["misfit"] < 0.5 * block["misfit"]


def test_the_frames_turn_and_the_tools_mass_are_measured(hand_log):
    robot, log = hand_log
    frame = _check(robot, log, ["sensor.frame=panda_link8"])["checks"]["frame"]
    assert frame["angle_deg"] == pytest.approx(45.0, abs=3.0)  # the hand is link8 turned 45 deg
    assert abs(frame["axis"][2]) > 0.98
    tool = _check(robot, log, ["sensor.tool.mass=0.0"])["checks"]["tool"]
    # the hand's 0.76 kg, seen through the joints of an arm modelled 5 % light
    assert tool["tool_mass"] == pytest.approx(0.76, abs=0.3)
    assert tool["tool_com"] is None  # a task of forces only shows no moment


def test_the_torque_convention_is_named(hand_log):
    robot, log = hand_log
    # the log holds the total torque, read as if the robot had left gravity out
    wrong = log._replace(tau=total_torque(robot, log.q, log.tau))
    setup = fdi.load_diagnosis_config(SENSOR_CONFIG)  # log.torque: without_gravity
    block = fdi.check_setup(
        setup.robot, setup.observer, setup.sensor, wrong, setup.momentum, setup.log.torque
    )
    assert block["likely_mistake"] == "torque"
    assert block["message"].startswith(
        "log.torque: the joints fit the reading with the torque total"
    )


def test_velocities_in_degrees_are_named(hand_log):
    robot, log = hand_log
    block = _check(robot, log._replace(v=np.degrees(log.v)))
    assert block["likely_mistake"] == "velocity_units"
    assert block["velocity_scale"] == pytest.approx(180.0 / np.pi, rel=0.01)
    assert block["message"].endswith("logged in deg/s, expected rad/s")


def test_a_bags_frame_id_other_than_the_sensors_is_one_line(hand_log, tmp_path, capsys):
    robot, log = hand_log
    bag = tmp_path / "hand_bag"
    fdi.write_bag(bag, robot, log, frame_id="ft_sensor_link")
    code = diagnose_main(
        [str(bag), "--config", str(SENSOR_CONFIG), "--set", "log.torque=total", "--check"]
    )
    assert code == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if "frame_id" in x]
    assert lines == [
        "fdi-diagnose: the log's wrench frame_id is ft_sensor_link, the config's sensor.frame "
        "'panda_hand'"
    ]


def test_diagnose_check_exits_2_on_a_wrong_sign(capsys):
    log = ROOT / "examples" / "logs" / "panda_ft_fault.csv.gz"
    args = [str(log), "--config", str(SENSOR_CONFIG), "--check"]
    assert diagnose_main(args) == 0
    assert "setup: the reading agrees with the joints" in capsys.readouterr().out
    assert diagnose_main([*args, "--set", "sensor.reports=wrench_by_arm"]) == 2
    assert "fdi-diagnose: setup: sensor.reports: the reading fits" in capsys.readouterr().err
