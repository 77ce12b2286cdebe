"""The streaming observer as a real 1 kHz loop feeds it: irregular periods, gaps, invalid
samples, timestamps, shapes, the sensor-health flag, and a saved and restored state.

The samples are those of a simulated fault run (the paper's arm, 2 s, the bias at 1 s),
so every check is against what the simulator's own observer did with the same samples.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import fdi
from fdi.config.experiment import load_config

from .conftest import CONFIGS, assert_close

ONSET = 1.0  # [s]


@pytest.fixture(scope="module")
def run():
    # the PI observer alone, learning on every sample as the paper's (with the momentum
    # observer's gate: tests/test_contact.py)
    alone = "momentum_observer={enabled: false}"
    cfg = load_config(
        CONFIGS / "reyes_kelly.yaml", ["simulation.horizon=2.0", f"fault.onset={ONSET}", alone]
    )
    result = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    return cfg, robot, fdi.from_series(robot, result.series, "sim"), result


def _feed(obs: fdi.FaultObserver, log: fdi.LogData, rows) -> list[fdi.Estimate]:
    out, prev = [], None
    for k in rows:
        out.append(
            obs.update(
                log.t[k], log.q[k], log.v[k], None if prev is None else log.tau[prev], log.wrench[k]
            )
        )
        prev = k
    return out


def test_update_and_step_give_the_simulators_estimate(run):
    cfg, robot, log, result = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    est = _feed(obs, log, range(len(log.t)))
    w = np.array([e.w for e in est])
    assert np.array_equal(w, result.series["w"])  # bit for bit
    assert np.array_equal([e.residual for e in est], result.series["residual"])
    assert obs.detection_time == result.summary.detection_time
    # step takes the same sample and leaves the same state
    other = fdi.FaultObserver(robot, cfg.observer)
    for k in range(len(log.t)):
        assert other.step(
            log.t[k], log.q[k], log.v[k], log.tau[k - 1] if k else None, log.wrench[k]
        )
    a, b = other.estimate(), obs.estimate()
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_dropped_samples_keep_the_logs_clock(run):
    # 0.5 % of the samples dropped at random (seed 1): each period is the actual one, so
    # the detection time is the log's, not a count of samples behind it
    cfg, robot, log, result = run
    rng = np.random.default_rng(1)
    drop = rng.choice(np.arange(1, len(log.t)), size=len(log.t) // 200, replace=False)
    rows = np.setdiff1d(np.arange(len(log.t)), drop)
    obs = fdi.FaultObserver(robot, cfg.observer)
    est = _feed(obs, log, rows)
    assert not any(e.gap for e in est) and all(e.valid for e in est)
    assert abs(obs.detection_time - result.summary.detection_time) <= 1.0e-3 + 1e-12
    assert_close(obs.w, result.series["w"][-1], rtol=0.0, atol=0.05)  # [N]


def test_a_gap_resynchronises_keeping_estimate_and_alarm(run):
    cfg, robot, log, _ = run
    assert cfg.observer.stream.max_gap == 0.01  # the default [s]
    k0, k1 = 1500, 1530  # 30 ms missing, after the detection
    rows = [*range(k0), *range(k1, len(log.t))]
    obs = fdi.FaultObserver(robot, cfg.observer)
    est = _feed(obs, log, rows)
    before, after = est[k0 - 1], est[k0]
    assert before.alarm and not before.gap
    assert after.gap and after.valid and after.alarm
    assert np.array_equal(after.w, before.w)  # nothing integrated over the gap
    assert after.residual == 0.0  # x_hat restarted at x
    assert sum(e.gap for e in est) == 1
    assert not any(e.gap for e in est[k0 + 1 :])


def test_a_nan_sample_is_skipped_and_leaves_the_state_untouched(run):
    cfg, robot, log, result = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(800))
    saved = obs.state_dict()
    for bad in ("q", "v", "tau", "f"):
        args = {"q": log.q[800], "v": log.v[800], "tau": log.tau[799], "f": log.wrench[800]}
        args[bad] = np.full_like(args[bad], np.nan if bad != "v" else np.inf)
        e = obs.update(log.t[799] + 1e-4 * (1 + "qvtf".index(bad[0])), **args)
        assert not e.valid and not e.adapting and e.sensor_ok
        now = obs.state_dict()
        assert all(np.array_equal(now[k], saved[k], equal_nan=True) for k in saved if k != "stream")
        assert np.all(np.isfinite(e.w)) and np.isfinite(e.residual)
    # the invalid samples sat between rows 799 and 800: the rest of the log then gives
    # exactly what an observer that never saw them gives, the fault found on time
    for k in range(800, len(log.t)):
        e = obs.update(log.t[k], log.q[k], log.v[k], log.tau[k - 1], log.wrench[k])
    assert obs.detection_time == result.summary.detection_time
    np.testing.assert_array_equal(e.w, result.series["w"][-1])


def test_a_run_of_invalid_samples_lowers_the_sensor_health_flag(run):
    cfg, robot, log, _ = run
    limit = cfg.observer.stream.invalid_limit
    assert limit == 10  # the default
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(1200))  # detected by now
    w = obs.w
    nan = np.full(2, np.nan)
    flags = []
    for i in range(limit):
        e = obs.update(log.t[1200] + i * 1e-4, log.q[1200], log.v[1200], log.tau[1199], nan)
        flags.append(e.sensor_ok)
    assert flags == [True] * (limit - 1) + [False]
    e = obs.update(log.t[1201], log.q[1201], log.v[1201], log.tau[1200], log.wrench[1201])
    assert e.valid and not e.sensor_ok  # latched until acknowledged
    obs.acknowledge()
    assert obs.sensor_ok and not obs.alarm
    np.testing.assert_array_equal(obs.w, e.w)  # the estimate is kept
    assert np.abs(w).max() > 1.0


def test_timestamps_must_increase(run):
    cfg, robot, log, _ = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(3))
    saved = obs.state_dict()
    for t in (float(log.t[2]), float(log.t[1])):  # repeated, then backwards
        msg = (
            f"update: t = {t!r} s is not after the previous sample's {float(log.t[2])!r} s; "
            "timestamps must increase"
        )
        with pytest.raises(fdi.FdiError, match=f"^{re.escape(msg)}$"):
            obs.update(t, log.q[3], log.v[3], log.tau[2], log.wrench[3])
    for t in (float("nan"), float("inf")):
        with pytest.raises(fdi.FdiError, match=rf"^update: t = {t}, expected a finite time \[s\]$"):
            obs.update(t, log.q[3], log.v[3], log.tau[2], log.wrench[3])
    with pytest.raises(fdi.FdiError, match=r"^update: t = 'soon', expected a time \[s\]$"):
        obs.update("soon", log.q[3], log.v[3], log.tau[2], log.wrench[3])
    now = obs.state_dict()
    assert all(np.array_equal(now[k], saved[k], equal_nan=True) for k in saved)


@pytest.mark.parametrize(
    ("arg", "value", "message"),
    [
        ("q", np.zeros(3), r"update: q has shape (3,), expected (2,)"),
        ("v", np.zeros((2, 1)), r"update: v has shape (2, 1), expected (2,)"),
        ("tau", 1.0, r"update: tau has shape (), expected (2,)"),
        ("f", ["a", "b"], r"update: f has dtype <U1, expected real numbers"),
        ("f", np.array([1j, 2.0]), r"update: f has dtype complex128, expected real numbers"),
    ],
)
def test_bad_arguments_are_named(run, arg, value, message):
    cfg, robot, log, _ = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    args = {"q": log.q[0], "v": log.v[0], "tau": log.tau[0], "f": log.wrench[0]}
    args[arg] = value
    with pytest.raises(fdi.FdiError, match=f"^{re.escape(message)}$"):
        obs.update(0.0, **args)


def test_state_round_trips_through_a_file(run, tmp_path):
    # a controller restart: save the state at row 1000, load it into a new observer, go on
    cfg, robot, log, _ = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(1000))
    path = obs.save_state(tmp_path / "observer.npz")
    restored = fdi.FaultObserver(robot, cfg.observer)
    restored.load_state(path)
    for k in range(1000, len(log.t)):
        a = obs.update(log.t[k], log.q[k], log.v[k], log.tau[k - 1], log.wrench[k])
        b = restored.update(log.t[k], log.q[k], log.v[k], log.tau[k - 1], log.wrench[k])
        assert a.residual == b.residual and np.array_equal(a.w, b.w) and a.alarm == b.alarm
    other = load_config(CONFIGS / "reyes_kelly.yaml", ["observer.gamma=[10000.0, 10000.0]"])
    stranger = fdi.FaultObserver(robot, other.observer)
    with pytest.raises(fdi.FdiError, match=r"^load_state_dict: the state is of another observer"):
        stranger.load_state(path)
    with pytest.raises(fdi.FdiError, match=r"^load_state: .*missing\.npz: cannot be read: No such"):
        stranger.load_state(tmp_path / "missing.npz")


def test_an_invalid_sample_after_a_gap_leaves_the_state_as_it_was(run):
    # the gap is acted on by the first valid sample after it, not by an invalid one
    cfg, robot, log, _ = run
    k0, k1 = 1500, 1530
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(k0))
    saved = obs.state_dict()
    nan = np.full(2, np.nan)
    e = obs.update(log.t[k1] - 1e-4, log.q[k1], log.v[k1], log.tau[k0 - 1], nan)
    assert not e.valid and not e.gap
    now = obs.state_dict()
    assert all(np.array_equal(now[k], saved[k], equal_nan=True) for k in saved if k != "stream")
    e = obs.update(log.t[k1], log.q[k1], log.v[k1], log.tau[k1 - 1], log.wrench[k1])
    assert e.valid and e.gap and e.residual == 0.0
    np.testing.assert_array_equal(e.w, saved["state.w"])


def _contact_config():
    from fdi.observers.momentum_params import MomentumConfig

    cfg = load_config(CONFIGS / "reyes_kelly.yaml")
    return MomentumConfig(gain=100.0, margin=0.1, hold=0.02, uncertainty=cfg.observer.uncertainty)


def test_both_observers_meet_the_observer_interface(run):
    cfg, robot, _, _ = run
    pi = fdi.FaultObserver(robot, cfg.observer)
    momentum = fdi.ContactObserver(robot, _contact_config())
    for obs in (pi, momentum):
        assert isinstance(obs, fdi.Observer)
        assert (obs.n, obs.m) == (robot.nv, robot.m)


def _same(x: object, y: object) -> bool:
    """Equal bit for bit, NaN equal to NaN (an estimate's fields: arrays, floats, names)."""
    if isinstance(x, (str, type(None))) or isinstance(y, (str, type(None))):
        return x == y
    return bool(np.array_equal(x, y, equal_nan=True))


def test_reset_forgets_everything_and_a_replay_is_bit_for_bit_the_first(run):
    cfg, robot, log, _ = run
    rows = range(0, len(log.t), 2)  # every other sample: a 2 ms log, past the fault's onset
    for make in (
        lambda: fdi.FaultObserver(robot, cfg.observer),
        lambda: fdi.ContactObserver(robot, _contact_config()),
    ):
        obs = make()
        first = _feed(obs, log, rows)
        assert first[-1].alarm  # the fault was seen: there is state to forget
        obs.reset()
        again = _feed(obs, log, rows)
        fresh = _feed(make(), log, rows)
        for a, b, c in zip(first, again, fresh, strict=True):
            for x, y, z in zip(a, b, c, strict=True):
                assert _same(x, y) and _same(y, z), (x, y, z)


def test_a_copy_goes_on_exactly_as_the_original_and_apart_from_it(run):
    cfg, robot, log, _ = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    half = len(log.t) // 2
    _feed(obs, log, range(half + 10))  # past the onset: an alarm and an estimate to carry
    twin = obs.copy()
    rest = range(half + 10, len(log.t))
    prev = half + 9
    for k in rest:
        args = (log.t[k], log.q[k], log.v[k], log.tau[prev], log.wrench[k])
        a, b = obs.update(*args), twin.update(*args)
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
        prev = k
    # and it is its own: feeding the twin alone leaves the original where it was
    before = obs.estimate()
    twin.update(log.t[-1] + 1e-3, log.q[-1], log.v[-1], log.tau[-1], log.wrench[-1] + 50.0)
    after = obs.estimate()
    assert all(np.array_equal(x, y) for x, y in zip(before, after, strict=True))
    assert not np.array_equal(twin.w, obs.w)
