"""The simulator, the plant, fault profiles, the CLI and the written results."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import fdi
from fdi import cli
from fdi.config import load_config
from fdi.faults import SensorFault
from fdi.plots import FIGURES
from fdi.results import atomic_write

from .conftest import CONFIGS

REAL = CONFIGS / "reyes_kelly.yaml"
IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"
REQUIRED_SERIES = (
    "t",
    "q",
    "v",
    "tau",
    "f_true",
    "f_measured",
    "fault_true",
    "w",
    "residual",
    "threshold",
    "alarm",
    "xi_true",
)


def test_plant_rk4_converges_with_substeps():
    # one RK4 step per millisecond against 16: the shipped setting is converged
    finals = []
    for sub in (1, 16):
        cfg = load_config(REAL, ["simulation.horizon=1.0", f"plant.substeps={sub}"])
        finals.append(fdi.simulate(cfg, "healthy").series["q"][-1])
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-7)


def test_coulomb_friction_opposes_motion_with_the_papers_magnitudes():
    cfg = load_config(REAL)
    plant = fdi.Plant(cfg.robot.build(), cfg.plant)
    np.testing.assert_allclose(plant.coulomb(np.array([1.0, 1.0])), [7.170, 1.734], rtol=1e-12)
    np.testing.assert_allclose(plant.coulomb(np.array([-1.0, -1.0])), [-8.049, -1.734], rtol=1e-12)
    np.testing.assert_array_equal(plant.coulomb(np.zeros(2)), 0.0)
    assert not fdi.Plant(cfg.robot.build(), cfg.plant, ideal=True).coulomb(np.ones(2)).any()


def _fault(kind, **extra):
    cfg = load_config(
        REAL,
        [f"fault={{kind: {kind}, onset: 1.0, {', '.join(f'{k}: {v}' for k, v in extra.items())}}}"],
    )
    return SensorFault(cfg.fault, np.random.default_rng(0), 1e-3)


def test_fault_profiles():
    f = np.array([3.0, -2.0])
    bias = _fault("bias", value="[10.0, 8.0]")
    np.testing.assert_array_equal(bias(0.999, f), f)
    np.testing.assert_array_equal(bias(1.0, f), f + [10.0, 8.0])
    drift = _fault("drift", value="[10.0, 8.0]", duration=2.0)
    np.testing.assert_allclose(drift(2.0, f), f + [5.0, 4.0])
    np.testing.assert_allclose(drift(9.0, f), f + [10.0, 8.0])
    gain = _fault("gain", scale=1.5)
    np.testing.assert_allclose(gain(1.5, f), 1.5 * f)
    stuck = _fault("stuck")
    np.testing.assert_array_equal(stuck(1.0, f), f)
    np.testing.assert_array_equal(stuck(2.0, 10 * f), f)
    spikes = _fault("spikes", value="1.0e+6", period=0.1)
    hits = [t for t in np.arange(1000, 1300) * 1e-3 if spikes(t, f)[0] > 1e5]
    np.testing.assert_allclose(hits, [1.0, 1.1, 1.2], atol=1e-9)


def test_every_output_and_figure_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    rc = cli.main(["--robot", str(REAL), "--out", str(out), "--set", "simulation.horizon=2.5"])
    assert rc == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["scenarios"]) == {"healthy", "fault", "accommodated"}
    assert summary["fdi_version"] == fdi.__version__
    for scenario, s in summary["scenarios"].items():
        for key in (
            "fault_onset",
            "detected",
            "detection_time",
            "false_alarms",
            "isolated_axes",
            "fault_true_final",
            "fault_estimate_final",
            "identification_error_final",
            "max_estimate_norm_before_fault",
            "impedance_error_rms_after_fault",
            "impedance_error_final",
            "wall_time_s",
            "realtime_factor",
        ):
            assert key in s, (scenario, key)
        data = np.load(out / f"{scenario}.npz")
        for key in REQUIRED_SERIES:
            assert key in data and len(data[key]) == 2501
        header = (out / f"{scenario}.csv").read_text().splitlines()[0].split(",")
        assert header[:3] == ["t", "q_0", "q_1"] and "xi_true_1" in header
    assert "results in" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (
            ["--set", "observer.gamma=-1.0"],
            "fdi-sim: error: observer.gamma: got -1.0 with smallest eigenvalue -1, expected a "
            "positive-definite matrix",
        ),
        (
            ["--set", "observer.gama=1.0"],
            "fdi-sim: error: observer.gama: unknown key; did you mean 'gamma'?",
        ),
        (
            ["--set", "simulation.dt"],
            "fdi-sim: error: --set: got 'simulation.dt', expected key.path=value",
        ),
        (["--set", "simulation.dt=[1"], "fdi-sim: error: --set simulation.dt: not valid YAML"),
    ],
)
def test_bad_set_values_exit_2_with_one_clear_line(argv, line, capsys, tmp_path):
    rc = cli.main(["--robot", str(REAL), "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(line), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def test_missing_config_exits_2(capsys):
    assert cli.main(["--robot", "no/such.yaml"]) == 2
    assert re.match(r"fdi-sim: error: config file not found", capsys.readouterr().err)


def test_interrupted_run_keeps_what_finished(tmp_path, monkeypatch):
    calls = {"n": 0}
    real_step = fdi.Plant.step

    def interrupting_step(self, *args, **kwargs):
        calls["n"] += 1
        # the healthy run takes 2500 plant steps (its first 2000, before the fault, shared
        # with the other two); the fault run then continues from sample 2000
        if calls["n"] == 2500 + 300:
            raise KeyboardInterrupt
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(fdi.Plant, "step", interrupting_step)
    out = tmp_path / "run"
    rc = cli.main(
        ["--robot", str(REAL), "--out", str(out), "--no-plots", "--set", "simulation.horizon=2.5"]
    )
    assert rc == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenarios"]["healthy"]["completed"] is True
    assert summary["scenarios"]["fault"]["completed"] is False
    assert len(np.load(out / "fault.npz")["t"]) == 2300  # samples 0..2299 were recorded
    assert "accommodated" not in summary["scenarios"]
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.json"

    def boom(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert not target.exists() and not list(tmp_path.iterdir())


def test_divergence_is_a_clear_error():
    cfg = load_config(
        IDEAL, ["simulation.horizon=0.5", "simulation.dt=0.05", "controller.kp=5.0e+6"]
    )
    with pytest.raises(fdi.SimulationError, match=r"healthy: the state became non-finite at t ="):
        fdi.simulate(cfg, "healthy", ideal=True)


@pytest.mark.parametrize(
    "assignments",
    [
        [],  # Coulomb friction: the forked runs
        ["plant.force_noise_std=0.5", "fault={kind: noise, onset: 1.0, std: 2.0}"],  # rng forks
        ["observer.detection={kind: constant, value: 1.0e-9}"],  # alarm before onset: no fork
    ],
)
def test_shared_prefix_gives_exactly_the_separate_runs(assignments):
    cfg = load_config(REAL, ["simulation.horizon=1.5", "fault.onset=1.0", *assignments])
    together = {r.name: r for r in fdi.simulate_all(cfg)}
    assert list(together) == list(fdi.SCENARIOS)
    for name in fdi.SCENARIOS:
        alone = fdi.simulate(cfg, name)
        for key, series in alone.series.items():
            np.testing.assert_array_equal(together[name].series[key], series, err_msg=key)
        for key in ("detected", "detection_time", "false_alarms", "fault_estimate_final"):
            assert together[name].summary[key] == alone.summary[key], key
