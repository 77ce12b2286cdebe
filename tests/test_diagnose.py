"""Diagnosing a logged run: every log format replays the simulator bit for bit, columns and
joints are matched by name, the torque convention and the sensor frame are applied, and
``fdi-diagnose`` writes its outputs and exits 2 on a bad log."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pinocchio as pin
import pytest

import fdi
from fdi.cli.diagnose import main as diagnose_main
from fdi.config.experiment import load_config
from fdi.io.atomic import write_csv
from fdi.logs.files import read_log, write_log
from fdi.logs.schema import LogConfig, from_table, to_table
from fdi.model.sensor import WRENCH, SensorConfig

from .conftest import CONFIGS, ROOT, assert_close

CONFIG = CONFIGS / "reyes_kelly.yaml"
COLUMNS = ("fx", "fy")


@pytest.fixture(scope="module")
def run():
    cfg = load_config(CONFIG, ["simulation.horizon=1.5", "fault.onset=1.0"])
    result = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    return cfg, robot, fdi.from_series(robot, result.series, "sim"), result


def _same_as_simulator(d: fdi.Diagnosis, result) -> None:
    # both observers, the momentum one first, as the loop runs them: the estimate learns
    # only where the diagnosis is a sensor fault, the same samples in both
    for key in ("w", "residual", "threshold", "dead_zone", "alarm", "diagnosis"):
        assert np.array_equal(d.series[key], result.series[key]), key
    assert d.summary["detection_time"] == result.summary.detection_time
    for key in ("diagnosis", "diagnosis_time", "diagnosis_final", "contact_link"):
        assert d.summary[key] == getattr(result.summary, key), key


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz", "log.parquet", "mcap", "sqlite3"])
def test_every_format_replays_the_simulator_bit_for_bit(run, tmp_path, name):
    cfg, robot, log, result = run
    path = tmp_path / name
    if name in ("mcap", "sqlite3"):
        fdi.write_bag(path, robot, log, storage=name)
    else:
        write_log(path, robot, log)
    back = read_log(path, robot, COLUMNS, LogConfig())
    for a, b in zip(back[:5], log[:5], strict=True):
        assert np.array_equal(a, b)
    _same_as_simulator(fdi.diagnose(back, robot, cfg.observer, momentum=cfg.momentum), result)


def test_columns_are_matched_by_name(run):
    _, robot, log, _ = run
    table = to_table(robot, log)
    shuffled = dict(reversed(list(table.items())))
    shuffled["q_gripper"] = np.zeros(len(log.t))  # a joint the model does not have
    got = from_table(shuffled, robot, COLUMNS, LogConfig(), "x")
    assert all(np.array_equal(a, b) for a, b in zip(got[:5], log[:5], strict=True))
    del shuffled["tau_joint2"]
    msg = (
        "x: no column tau_joint2; expected t, q_/v_/tau_<joint> for the joints joint1, joint2 "
        "and the wrench fx, fy"
    )
    with pytest.raises(fdi.LogError, match=f"^{re.escape(msg)}$"):
        from_table(shuffled, robot, COLUMNS, LogConfig(), "x")
    table["t"] = table["t"].copy()
    table["t"][5] = table["t"][4]
    msg = "x: t = 0.004 s at row 5 is not after row 4's 0.004 s; timestamps must increase"
    with pytest.raises(fdi.LogError, match=f"^{re.escape(msg)}$"):
        from_table(table, robot, COLUMNS, LogConfig(), "x")


def test_a_bag_is_matched_by_joint_name_and_stamp(run, tmp_path):
    # a driver's joint order (reversed, with a finger the model does not have) and a wrench
    # topic that dropped every 100th message: those samples are invalid, the rest exact
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    cfg, robot, log, result = run
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    path = tmp_path / "driver"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection("/arm/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
        cw = w.add_connection("/ft/wrench", "geometry_msgs/msg/WrenchStamped", typestore=ts)
        for k, t in enumerate(log.t.tolist()):
            ns = round(t * 1e9)
            head = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id="ft",
            )
            js = T["sensor_msgs/msg/JointState"](
                header=head,
                name=["finger", "joint2", "joint1"],
                position=np.array([0.01, log.q[k, 1], log.q[k, 0]]),
                velocity=np.array([0.0, log.v[k, 1], log.v[k, 0]]),
                effort=np.array([0.0, log.tau[k, 1], log.tau[k, 0]]),
            )
            # received 3 ms late: the stamps, not the receive times, are the sample times
            w.write(cj, ns + 3_000_000, ts.serialize_cdr(js, "sensor_msgs/msg/JointState"))
            if k % 100 == 50:
                continue
            v3 = T["geometry_msgs/msg/Vector3"]
            wr = T["geometry_msgs/msg/WrenchStamped"](
                header=head,
                wrench=T["geometry_msgs/msg/Wrench"](
                    force=v3(x=log.wrench[k, 0], y=log.wrench[k, 1], z=0.0),
                    torque=v3(x=0.0, y=0.0, z=0.0),
                ),
            )
            w.write(cw, ns + 1_000_000, ts.serialize_cdr(wr, "geometry_msgs/msg/WrenchStamped"))
    lc = LogConfig(joint_states="/arm/joint_states", wrench="/ft/wrench")
    back = read_log(path, robot, COLUMNS, lc)
    for a, b in zip(back[:4], log[:4], strict=True):
        assert np.array_equal(a, b)
    dropped = np.arange(len(log.t)) % 100 == 50
    assert np.all(np.isnan(back.wrench[dropped])) and np.array_equal(
        back.wrench[~dropped], log.wrench[~dropped]
    )
    d = fdi.diagnose(back, robot, cfg.observer, momentum=cfg.momentum)
    assert d.summary["invalid_samples"] == dropped.sum() and d.summary["sensor_ok_final"]
    assert abs(d.summary["detection_time"] - result.summary.detection_time) <= 1.0e-3 + 1e-12
    with pytest.raises(fdi.LogError, match=r"no topic '/joint_states'; the bag has /arm/joint"):
        read_log(path, robot, COLUMNS, LogConfig())


def test_torque_without_gravity_gets_gravity_back(run):
    cfg, robot, log, result = run
    g = np.stack([robot.gravity(q) for q in log.q])
    table = to_table(robot, log._replace(tau=log.tau - g))
    back = from_table(table, robot, COLUMNS, LogConfig(torque="without_gravity"), "franka")
    assert_close(back.tau, log.tau, rtol=0, atol=1e-12)
    d = fdi.diagnose(back, robot, cfg.observer, momentum=cfg.momentum)
    assert d.summary["detection_time"] == result.summary.detection_time
    assert_close(d.series["w"], result.series["w"], rtol=0, atol=1e-6)


def test_a_reading_in_the_sensor_frame_gives_the_same_diagnosis(run):
    # the task-frame force turned into what a sensor 'ft' (5 cm back along the end
    # effector's y, axes turned 90 deg about z) reports, wrench_on_sensor, with a 1.2 kg
    # tool: converted back, the diagnosis is the simulator's to rounding
    cfg, robot, log, result = run
    model = robot.model.copy()
    ee = model.frames[robot.frame_id]
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    placement = ee.placement * pin.SE3(rz, np.array([0.0, 0.05, 0.0]))
    model.addFrame(
        pin.Frame("ft", ee.parentJoint, robot.frame_id, placement, pin.FrameType.OP_FRAME)
    )
    robot = fdi.Robot(model, robot.ee_frame, robot.task, robot.damping, robot.name)
    mass, com = 1.2, np.array([0.0, -0.03, 0.0])
    data = model.createData()
    g = np.array(model.gravity.linear)
    reading = np.zeros((len(log.t), 6))
    fid = model.getFrameId("ft")
    for k, q in enumerate(log.q):
        pin.framesForwardKinematics(model, data, q)
        S, E = data.oMf[fid], data.oMf[robot.frame_id]
        F = np.array([log.wrench[k, 0], log.wrench[k, 1], 0.0])  # no moment about E
        hold = -mass * (S.rotation.T @ g)
        f_s = S.rotation.T @ F + hold
        m_s = -S.rotation.T @ np.cross(S.translation - E.translation, F) + np.cross(com, hold)
        reading[k] = -np.concatenate([f_s, m_s])  # on_sensor: the tool side's wrench
    sensor = SensorConfig(frame="ft", reports="wrench_on_sensor", tool_mass=mass, tool_com=com)
    d = fdi.diagnose(
        log._replace(wrench=reading, columns=WRENCH),
        robot,
        cfg.observer,
        sensor,
        momentum=cfg.momentum,
    )
    assert_close(d.series["f"], log.wrench, rtol=0, atol=1e-10)
    assert d.summary["detection_time"] == result.summary.detection_time
    assert_close(d.series["w"], result.series["w"], rtol=0, atol=1e-6)


def test_fdi_sim_log_through_fdi_diagnose(run, tmp_path, capsys):
    _, robot, log, result = run
    path = tmp_path / "fault.log.csv"
    write_log(path, robot, log)
    out = tmp_path / "diag"
    args = [str(path), "--config", str(CONFIG), "--out", str(out), "--no-plots"]
    assert diagnose_main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["detection_time"] == result.summary.detection_time
    assert s["isolated_axes"] == ["x", "y"] and s["samples"] == len(log.t)
    assert s["invalid_samples"] == 0 and s["gaps"] == 0 and s["sensor_ok_final"]
    assert np.array_equal(np.load(out / "diagnosis.npz")["w"], result.series["w"])
    header = (out / "diagnosis.csv").read_text().splitlines()[0]
    assert header.startswith("t,f_x,f_y,residual,threshold,dead_zone,w_x,w_y,alarm,valid")
    # a log without a column, a missing file, a config with an unknown section: exit 2
    table = to_table(robot, log)
    del table["v_joint1"]
    bad = tmp_path / "bad.csv"
    write_csv(bad, table, list(table))
    capsys.readouterr()
    assert diagnose_main([str(bad), "--config", str(CONFIG), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"fdi-diagnose: error: {bad}: no column v_joint1;") and "\n" not in err
    assert diagnose_main([str(tmp_path / "none.csv"), "--config", str(CONFIG)]) == 2
    assert capsys.readouterr().err.strip().endswith("none.csv: no such file or folder")
    cfg_bad = tmp_path / "bad.yaml"
    cfg_bad.write_text(
        CONFIG.read_text()
        .replace("robot:\n", "robots: {}\nrobot:\n", 1)
        .replace("../robots", str(CONFIGS.parent / "robots"))
    )
    assert diagnose_main([str(path), "--config", str(cfg_bad)]) == 2
    assert (
        "robots: unknown section; an observer config has robot, observer, sensor, log"
        in capsys.readouterr().err
    )


def test_the_shipped_example_log_is_diagnosed_as_documented(tmp_path):
    # README and docs/integrators.md: the Panda log with its sensor in the hand's frame
    out = tmp_path / "panda_ft"
    log = ROOT / "examples" / "logs" / "panda_ft_fault.csv.gz"
    assert (
        diagnose_main(
            [str(log), "--config", str(ROOT / "examples" / "panda_ft.yaml"), "--out", str(out)]
        )
        == 0
    )
    s = json.loads((out / "summary.json").read_text())
    assert s["detection_time"] == 2.0 and s["isolated_axes"] == ["x", "y", "z"]
    w = s["fault_estimate_final"]
    assert s["robot"]["axes"] == ["x", "y", "z"]
    assert_close(w, [24.14, 12.58, -13.34], rtol=0.0, atol=0.005)  # [N], as documented
    assert s["invalid_samples"] == 3 and s["gaps"] == 0 and s["sensor_ok_final"]
    assert s["residual_ratio_max_before_alarm"] < 0.25
    for name in ("residual.png", "estimate.png", "alarm.png"):
        assert (out / name).stat().st_size > 10_000
    assert s["setup"]["ok"] and s["clock"] == {"kind": "nominal", "period": 0.001}
    _viewer_bag_holds_the_series(out, s)


def _viewer_bag_holds_the_series(out, s) -> None:
    """diagnosis_bag/, read by rosbags' own reader: every documented topic, one message
    per sample on the log's stamps, the last estimate and diagnosis the summary's."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from fdi.logs.diagnosis_bag import TOPICS

    series = np.load(out / "diagnosis.npz")
    with AnyReader(
        [out / "diagnosis_bag"], default_typestore=get_typestore(Stores.ROS2_HUMBLE)
    ) as r:
        assert {c.topic: c.msgtype for c in r.connections} == TOPICS
        assert {c.topic: c.msgcount for c in r.connections} == dict.fromkeys(TOPICS, s["samples"])
        last, stamps = {}, []
        for conn, ns, raw in r.messages():
            last[conn.topic] = r.deserialize(raw, conn.msgtype)
            if conn.topic == "/fdi/residual":
                stamps.append(ns)
    # the log's stamps, here on the millisecond ticks (0.5 % of the rows dropped)
    assert np.array_equal(np.array(stamps), np.rint(series["t"] * 1e9).astype(np.int64))
    f = last["/fdi/estimate"].wrench.force
    assert_close([f.x, f.y, f.z], s["fault_estimate_final"], rtol=0.0, atol=1e-12)
    assert last["/fdi/diagnosis"].data == s["diagnosis_final"]
    assert last["/fdi/alarm"].data is True


def test_fdi_sim_writes_its_log(tmp_path):
    from fdi.cli.sim import main as sim_main

    out = tmp_path / "sim"
    args = ["--robot", str(CONFIG), "--out", str(out), "--scenario", "fault", "--no-plots"]
    assert sim_main([*args, "--set", "simulation.horizon=0.05", "--log", "csv.gz"]) == 0
    robot = load_config(CONFIG).robot.build()
    log = read_log(out / "fault.log.csv.gz", robot, COLUMNS, LogConfig())
    series = np.load(out / "fault.npz")
    assert np.array_equal(log.v, series["v_measured"]) and np.array_equal(
        log.wrench, series["f_measured"]
    )
    assert sorted(p.name for p in out.iterdir()) == [
        "fault.log.csv.gz",
        "fault.npz",
        "summary.json",
    ]


def test_the_integrators_guide_lists_every_diagnosis_series():
    from fdi.logs.diagnosis import DIAGNOSIS_SERIES

    text = (ROOT / "docs" / "integrators.md").read_text()
    for s in DIAGNOSIS_SERIES:
        assert f"`{s.name}`" in text, s.name


def test_an_alarm_on_the_first_judged_sample_leaves_no_healthy_ratio():
    # a bias from t = 0: the alarm latches on the second sample, the first one the observer
    # can judge; the first sample's residual is zero by construction, not a healthy margin
    cfg = load_config(CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=0.1", "fault.onset=0.0"])
    r = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    d = fdi.diagnose(
        fdi.from_series(robot, r.series, "sim"), robot, cfg.observer, momentum=cfg.momentum
    )
    assert d.summary["detection_time"] == pytest.approx(1e-3, abs=1e-12)
    assert d.summary["residual_ratio_max_before_alarm"] is None


def test_the_nominal_clock_takes_back_what_the_stamps_jitter_took(run, tmp_path):
    """Stamps jittered by +-50 us (seed 0): read on the nominal clock (the default), the
    log is the simulator's again, bit for bit; on the stamps, the same samples give another
    residual. The jitter is reported either way."""
    cfg, robot, log, result = run
    rng = np.random.default_rng(0)
    t = log.t + rng.uniform(-50e-6, 50e-6, len(log.t))
    t[0] = log.t[0]
    path = write_log(tmp_path / "jitter.csv", robot, log._replace(t=t))
    nominal = read_log(path, robot, COLUMNS, LogConfig())
    assert np.array_equal(nominal.t, log.t)
    assert 25e-6 < nominal.jitter[0] < 35e-6 and 49e-6 < nominal.jitter[1] <= 50e-6
    _same_as_simulator(fdi.diagnose(nominal, robot, cfg.observer, momentum=cfg.momentum), result)
    stamps = read_log(path, robot, COLUMNS, LogConfig(clock="stamps"))
    assert np.array_equal(stamps.t, t) and stamps.jitter == nominal.jitter
    d = fdi.diagnose(stamps, robot, cfg.observer, momentum=cfg.momentum)
    assert not np.array_equal(d.series["residual"], result.series["residual"])


def test_the_nominal_clock_keeps_a_gap_and_refuses_two_samples_in_one_tick(run, tmp_path):
    _, robot, log, _ = run
    keep = np.ones(len(log.t), dtype=bool)
    keep[100] = False  # a dropped sample: two periods between rows 99 and 100
    dropped = log._replace(**{k: getattr(log, k)[keep] for k in ("t", "q", "v", "tau", "wrench")})
    back = read_log(write_log(tmp_path / "gap.csv", robot, dropped), robot, COLUMNS, LogConfig())
    assert back.t[100] - back.t[99] == pytest.approx(2e-3, abs=1e-15)
    # row 51 stamped 0.4 ms after row 50: it rounds to row 50's tick
    t = np.where(np.arange(len(log.t)) == 51, 0.0504, log.t)
    bad = write_log(tmp_path / "bad.csv", robot, log._replace(t=t))
    with pytest.raises(fdi.LogError) as err:
        read_log(bad, robot, COLUMNS, LogConfig(period=1e-3))
    assert str(err.value) == (
        f"{bad}: log.clock: nominal: rows 50 and 51 (t = 0.05, 0.0504 s) fall on one tick of "
        "the 0.001 s period; expected one sample per period (log.period) or log.clock: stamps"
    )
