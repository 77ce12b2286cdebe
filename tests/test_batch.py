"""Batches on the compiled engine: a run inside a batch is bit for bit the run alone."""

from __future__ import annotations

import numpy as np

import fdi
from fdi.sim.batch import simulate_batch, vary

from .conftest import CONFIGS, assert_close

OVER = ["simulation.horizon=0.5", "fault.onset=0.25", "plant.force_noise_std=0.2"]


def _drop_timing(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in ("wall_time_s", "realtime_factor")}


def test_a_run_in_a_batch_is_the_run_alone_whatever_the_threads():
    base = fdi.load_config(CONFIGS / "reyes_kelly.yaml", OVER)
    robot = base.robot.build()
    rng = np.random.default_rng(60)
    configs = [
        vary(
            base,
            q0=rng.uniform([-0.8, 1.0], [0.2, 2.0]),
            fault_value=rng.uniform(-15, 15, 2),
            seed=i,
            robot=robot,
        )
        for i in range(6)
    ]
    scenarios = ["healthy", "fault", "accommodated"] * 2
    one = simulate_batch(configs, scenarios, record=True, workers=1)
    two = simulate_batch(configs, scenarios, record=True, workers=2)
    for cfg, name, a, b in zip(configs, scenarios, one, two, strict=True):
        alone = fdi.simulate(cfg, name, robot=robot)
        for key, x in alone.series.items():
            np.testing.assert_array_equal(a.series[key], x, err_msg=key)
            np.testing.assert_array_equal(b.series[key], x, err_msg=key)
        assert _drop_timing(a.summary.to_dict()) == _drop_timing(alone.summary.to_dict())
        assert _drop_timing(b.summary.to_dict()) == _drop_timing(alone.summary.to_dict())
    # and the runs differ from each other: each drew its own noise and posture
    assert not np.array_equal(one[0].series["f_measured"], one[3].series["f_measured"])


def test_vary_designs_the_gains_at_the_new_posture_as_a_config_load_does():
    q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.5]
    base = fdi.load_config(CONFIGS / "panda.yaml")
    loaded = fdi.load_config(CONFIGS / "panda.yaml", [f"initial.q={q}"])
    varied = vary(base, q0=np.array(q))
    np.testing.assert_array_equal(varied.simulation.q0, loaded.simulation.q0)
    np.testing.assert_array_equal(varied.observer.Lambda, loaded.observer.Lambda)
    assert_close(varied.observer.Gamma, loaded.observer.Gamma, rtol=1e-13, atol=0.0)
    assert not np.allclose(varied.observer.Gamma, base.observer.Gamma)


def test_a_failing_run_is_reported_not_raised():
    ok = fdi.load_config(CONFIGS / "reyes_kelly_ideal.yaml", ["simulation.horizon=0.5"])
    bad = fdi.load_config(
        CONFIGS / "reyes_kelly_ideal.yaml",
        ["simulation.horizon=0.5", "simulation.dt=0.05", "controller.kp=5.0e+6"],
    )
    good, broken = simulate_batch([ok, bad], "healthy", ideal=True)
    assert good.error is None and good.completed
    assert broken.error.startswith("healthy: the state ") and not broken.completed
