"""Joint limits: the true arm's stops (``fdi.world.joint_limits``) and the observer that
holds at them (``fdi.observers.at_limit``)."""

from __future__ import annotations

import numpy as np
import pytest

import fdi
from fdi.config.experiment import load_config
from fdi.core.errors import ConfigError
from fdi.world.joint_limits import OMEGA_STEP, joint_stops, limit_torque, no_stops
from fdi.world.pinocchio_plant import Plant
from fdi.world.plant import plant_params

from .conftest import CONFIGS, assert_close

REAL = CONFIGS / "reyes_kelly.yaml"
UPPER = 3.14159265  # the paper arm's URDF: both joints within [-UPPER, UPPER] [rad]


@pytest.fixture(scope="module")
def arm():
    cfg = load_config(REAL)
    robot = cfg.robot.build()
    q0 = np.array([-0.5, UPPER - 0.1])
    return cfg, robot, q0, joint_stops(robot, q0, 1.0e-3)


def test_the_stops_are_critically_damped_at_a_fifth_of_rk4s_limit(arm):
    _, robot, q0, L = arm
    lo, hi = robot.limits
    assert_close(L.lower, lo, rtol=0, atol=0)
    assert_close(L.upper, hi, rtol=0, atol=0)
    inertia = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q0)))
    omega = OMEGA_STEP / 1.0e-3
    assert_close(L.stiffness, inertia * omega**2, rtol=1e-14, atol=0)
    assert_close(L.damping / (2.0 * np.sqrt(L.stiffness * inertia)), [1.0, 1.0], rtol=1e-12, atol=0)


def test_a_stop_pushes_out_only_and_only_past_the_limit(arm):
    _, _, _, L = arm
    k, d = L.stiffness[1], L.damping[1]
    cases = [  # (q2, v2, expected torque on joint 2)
        (UPPER - 1e-3, 5.0, 0.0),  # inside the range: nothing, however fast
        (UPPER + 1e-3, 0.0, -k * 1e-3),  # the spring
        (UPPER + 1e-3, 0.05, -(k * 1e-3 + d * 0.05)),  # into the stop: spring and damper
        (UPPER + 1e-3, -50.0, 0.0),  # leaving fast: the damper would pull, and is cut
        (-UPPER - 2e-3, 0.0, k * 2e-3),  # the lower stop pushes up
    ]
    for q2, v2, want in cases:
        out = np.zeros(2)
        touching = limit_torque(L, np.array([0.0, q2]), np.array([0.0, v2]), out)
        assert touching == (abs(q2) > UPPER)
        assert_close(out, [0.0, want], rtol=1e-10, atol=0)  # q2 - UPPER loses digits
    out = np.zeros(2)
    assert not limit_torque(no_stops(2), np.array([0.0, 4.0]), np.zeros(2), out)
    assert not out.any()


def test_an_arm_resting_on_its_stop_sinks_to_the_static_penetration(arm):
    # joint 2 pushed up against its upper stop by 5 N m over gravity, joint 1 held by its
    # gravity torque: at rest the stop carries the 5 N m, so it sinks by 5 / k (joint 1,
    # balanced on the hanging-up posture, still creeps at 1e-5 rad/s after 3 s)
    cfg, robot, _, L = arm
    plant = Plant(robot, plant_params(cfg.plant, robot.damping, ideal=True, substeps=1, stops=L))
    q, v = np.array([-0.5, UPPER - 1e-3]), np.zeros(2)
    tau = robot.gravity(np.array([-0.5, UPPER])) + [0.0, 5.0]
    for k in range(3000):
        q, v = plant.step(1e-3 * k, q, v, tau, 1e-3, (0, np.zeros(1), False))
    assert abs(v[1]) < 1e-6
    net = (tau - robot.gravity(q))[1]
    assert_close(q[1] - UPPER, net / L.stiffness[1], rtol=1e-5, atol=0)


def test_the_observer_holds_at_a_limit_and_not_elsewhere():
    # a still arm whose joint 2 rests on its stop: the reaction (20 N m) is a torque the
    # model does not have. Without the hold it is an alarm and a learned 'force'; with it
    # the samples are flagged, and nothing is learned or detected
    robot = load_config(REAL).robot.build()
    results = {}
    for enabled in (True, False):
        ocfg = load_config(REAL, ["observer.gate=none", f"observer.joint_limits.enabled={enabled}"])
        obs = fdi.FaultObserver(robot, ocfg.observer)
        q = np.array([-0.5, UPPER + 1e-4])
        tau = robot.gravity(q) + [0.0, 20.0]  # the stop pushes back with 20 N m
        for k in range(200):
            est = obs.update(1e-3 * k, q, np.zeros(2), None if k == 0 else tau, np.zeros(2))
        results[enabled] = est
    held, free = results[True], results[False]
    assert held.at_limit and not held.alarm and not held.w.any() and not held.adapting
    assert not free.at_limit and free.alarm and np.linalg.norm(free.w) > 1.0


def test_the_hold_outlasts_the_limit_by_its_hold_time():
    cfg = load_config(REAL, ["observer.joint_limits={enabled: true, margin: 0.01, hold: 0.02}"])
    robot = cfg.robot.build()
    obs = fdi.FaultObserver(robot, cfg.observer)
    inside, at = np.array([-0.5, 1.5]), np.array([-0.5, UPPER - 0.005])  # 5 mrad from it
    flags = []
    for k in range(60):
        q = at if 10 <= k < 20 else inside
        tau = robot.gravity(q)
        flags.append(obs.update(1e-3 * k, q, np.zeros(2), None if k == 0 else tau, np.zeros(2)))
    held = [k for k, e in enumerate(flags) if e.at_limit]
    assert held == list(range(10, 39))  # the last sample at the limit is k = 19, + 19 ms


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "observer.joint_limits.margin=-0.1",
            "observer.joint_limits.margin: got -0.1, expected a number >= 0",
        ),
        (
            "observer.joint_limits.hold=-1.0",
            "observer.joint_limits.hold: got -1.0, expected a number >= 0",
        ),
        ("plant.joint_limits=3", "plant.joint_limits: got 3, expected true or false"),
    ],
)
def test_bad_limit_settings_name_the_key(override, message):
    with pytest.raises(ConfigError) as err:
        load_config(REAL, [override])
    assert str(err.value) == message


def test_a_run_that_reaches_a_stop_says_so_and_both_engines_agree():
    # the Panda near joint 4's lower limit (-3.0718 rad) with no null-space stiffness:
    # the biased reading swings it onto the stop within the run
    cfg = fdi.load_config(
        CONFIGS / "panda.yaml",
        [
            "simulation.horizon=0.5",
            "fault.onset=0.1",
            "controller.null_space={stiffness: 0.0, damping: 10.0}",
            "initial.q=[0.0, -0.785, 0.0, -3.0, 0.0, 1.571, 0.785]",
            "observer.joint_limits.enabled=true",
        ],
    )
    robot = cfg.robot.build()
    fast = fdi.simulate(cfg, "fault", robot=robot, engine="compiled")
    slow = fdi.simulate(cfg, "fault", robot=robot, engine="reference")
    assert fast.summary.joint_limit_violations > 0
    assert fast.summary.joint_limit_violations == slow.summary.joint_limit_violations
    np.testing.assert_array_equal(fast.series["at_limit"], slow.series["at_limit"])
    assert_close(fast.series["q"], slow.series["q"], rtol=0, atol=1e-9)
    assert_close(fast.series["w"], slow.series["w"], rtol=0, atol=1e-8)
    # the stop holds the joint: at most a few mrad past the limit
    assert fast.series["q"][:, 3].min() > -3.0718 - 5e-3
    held = fast.series["at_limit"]
    adapting = fast.series["adapting"]
    assert held.any() and not (held & adapting).any()
