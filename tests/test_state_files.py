"""A saved state is read back only if it is the observer's own (docs/reliability.md, "Saved
state"), and both streaming observers take a sample the same careful way
("Streaming"): one line for what is wrong, never a NaN estimate."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

import fdi
from fdi.observers.momentum_params import MomentumConfig

from .conftest import CONFIGS

REAL = CONFIGS / "reyes_kelly.yaml"


@pytest.fixture(scope="module")
def run():
    cfg = fdi.load_config(REAL, ["simulation.horizon=0.6", "fault.onset=0.3"])
    result = fdi.simulate(cfg, "fault")
    robot = cfg.robot.build()
    return cfg, robot, fdi.from_series(robot, result.series, "sim")


def _observers(cfg, robot):
    momentum = MomentumConfig(100.0, 0.1, 0.02, cfg.observer.uncertainty)
    return {
        "FaultObserver": fdi.FaultObserver(robot, cfg.observer),
        "ContactObserver": fdi.ContactObserver(robot, momentum),
    }


def _feed(obs, log, rows):
    out, prev = [], None
    for k in rows:
        tau = None if prev is None else log.tau[prev]
        out.append(obs.update(log.t[k], log.q[k], log.v[k], tau, log.wrench[k]))
        prev = k
    return out


def _saved(run, tmp_path: Path) -> Path:
    cfg, robot, log = run
    obs = fdi.FaultObserver(robot, cfg.observer)
    _feed(obs, log, range(400))
    return obs.save_state(tmp_path / "state.npz")


@pytest.mark.parametrize("damage", ["empty", "truncated", "not a zip"])
def test_a_damaged_state_file_is_one_line(damage, run, tmp_path):
    cfg, robot, _ = run
    path = _saved(run, tmp_path)
    data = path.read_bytes()
    path.write_bytes(
        {"empty": b"", "truncated": data[: len(data) // 2], "not a zip": b"x" * 99}[damage]
    )
    with pytest.raises(fdi.FdiError, match=rf"^load_state: {path}: not a state file of fdi \("):
        fdi.FaultObserver(robot, cfg.observer).load_state(path)


def test_a_state_that_inflates_beyond_a_state_is_refused_before_it_is(run, tmp_path):
    cfg, robot, _ = run
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("state.w.npy", b"\0" * (64 * 2**20))  # 64 MiB of zeros, 64 kB on disk
    assert bomb.stat().st_size < 2**20
    with pytest.raises(fdi.FdiError, match=r"its arrays inflate to 67108864 bytes, expected a"):
        fdi.FaultObserver(robot, cfg.observer).load_state(bomb)


@pytest.mark.parametrize(("key", "index"), [("state.w", 0), ("state.e", 3), ("q_prev", 1)])
def test_a_state_holding_nan_is_refused(key, index, run, tmp_path):
    cfg, robot, _ = run
    saved = dict(np.load(_saved(run, tmp_path)))
    saved[key] = saved[key].copy()
    saved[key].reshape(-1)[index] = np.nan
    obs = fdi.FaultObserver(robot, cfg.observer)
    with pytest.raises(
        fdi.FdiError,
        match=rf"^load_state_dict: {key} holds nan at index {index}, expected a finite number$",
    ):
        obs.load_state_dict(saved)
    assert np.all(np.isfinite(obs.w))  # nothing was restored


def test_a_state_restores_exactly_and_goes_on_as_the_original(run, tmp_path):
    cfg, robot, log = run
    original = fdi.FaultObserver(robot, cfg.observer)
    _feed(original, log, range(400))
    path = original.save_state(tmp_path / "s.npz")
    back = fdi.FaultObserver(robot, cfg.observer)
    back.load_state(path)
    prev = 399
    for k in range(400, len(log.t)):
        args = (log.t[k], log.q[k], log.v[k], log.tau[prev], log.wrench[k])
        a, b = original.update(*args), back.update(*args)
        assert np.array_equal(a.w, b.w) and a.residual == b.residual
        prev = k


@pytest.mark.parametrize("name", ["FaultObserver", "ContactObserver"])
def test_both_observers_refuse_a_time_that_goes_back_even_after_an_invalid_sample(name, run):
    cfg, robot, log = run
    obs = _observers(cfg, robot)[name]
    obs.update(log.t[0], log.q[0], log.v[0], None, log.wrench[0])
    nan = np.full_like(log.v[1], np.nan)
    assert not obs.update(log.t[2], log.q[2], nan, log.tau[0], log.wrench[2]).valid
    with pytest.raises(fdi.FdiError, match=r"is not after the previous sample's 0\.002 s"):
        obs.update(log.t[1], log.q[1], log.v[1], log.tau[0], log.wrench[1])


@pytest.mark.parametrize("name", ["FaultObserver", "ContactObserver"])
@pytest.mark.parametrize(
    ("argument", "value", "message"),
    [
        ("t", "soon", r"^update: t = 'soon', expected a time \[s\]$"),
        ("t", None, r"^update: t = None, expected a time \[s\]$"),
        (
            "q",
            np.array([0.1 + 1j, 0.2]),
            r"^update: q has dtype complex128, expected real numbers$",
        ),
        ("v", np.zeros(3), r"^update: v has shape \(3,\), expected \(2,\)$"),
        ("f", ["a", "b"], r"^update: f has dtype <U1, expected real numbers$"),
    ],
)
def test_both_observers_refuse_what_is_not_a_sample_naming_the_argument(
    name, argument, value, message, run
):
    cfg, robot, log = run
    obs = _observers(cfg, robot)[name]
    sample = {"t": log.t[0], "q": log.q[0], "v": log.v[0], "f": log.wrench[0]}
    sample[argument] = value
    with pytest.raises(fdi.FdiError, match=message):
        obs.update(sample["t"], sample["q"], sample["v"], None, sample["f"])


@pytest.mark.parametrize("name", ["FaultObserver", "ContactObserver"])
@pytest.mark.parametrize("channel", ["q", "v", "tau", "f"])
def test_one_sample_of_1e300_in_either_observer_is_skipped_and_harms_nothing(name, channel, run):
    cfg, robot, log = run
    clean = _feed(_observers(cfg, robot)[name], log, range(len(log.t)))
    obs = _observers(cfg, robot)[name]
    k = 250
    got, prev = [], None
    for i in range(len(log.t)):
        sample = {"q": log.q[i], "v": log.v[i], "f": log.wrench[i]}
        tau = None if prev is None else log.tau[prev].copy()
        if i == k:
            if channel == "tau":
                tau[0] = 1e300
            else:
                sample[channel] = sample[channel] * 0 + 1e300
        got.append(obs.update(log.t[i], sample["q"], sample["v"], tau, sample["f"]))
        prev = i
    assert [i for i, e in enumerate(got) if not e.valid] == [k]
    residual = (lambda e: e.residual) if name == "FaultObserver" else (lambda e: e.ratio)
    assert all(np.isfinite(residual(e)) for e in got)
    last, ref = got[-1], clean[-1]
    assert last.alarm == ref.alarm
    if name == "FaultObserver":
        assert np.all(np.isfinite(last.w)) and np.abs(last.w - ref.w).max() < 0.1  # [N]
    else:
        assert last.diagnosis == ref.diagnosis


def test_the_contact_observers_sensor_health_and_gaps_are_the_fault_observers(run):
    cfg, robot, log = run
    obs = _observers(cfg, robot)["ContactObserver"]
    obs.update(log.t[0], log.q[0], log.v[0], None, log.wrench[0])
    nan = np.full_like(log.wrench[0], np.nan)
    for k in range(1, 11):  # stream.invalid_limit: 10 in a row
        e = obs.update(log.t[k], log.q[k], log.v[k], log.tau[k - 1], nan)
    assert not e.valid and not e.sensor_ok
    obs.acknowledge()
    e = obs.update(log.t[200], log.q[200], log.v[200], log.tau[199], log.wrench[200])
    assert e.valid and e.sensor_ok and e.gap  # 0.19 s after the last valid sample
    assert np.all(np.isfinite(e.residual))
