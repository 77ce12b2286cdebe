"""The sampled-data bound and the alarm policy: a diagnosis that holds at 1 kHz."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import fdi
from fdi.sim.batch import simulate_batch, vary
from fdi.world.faults import Bias
from fdi.world.interaction import Hand, Ramp, Sine, Tanh

from .conftest import CONFIGS

REAL = CONFIGS / "reyes_kelly.yaml"
IDEAL = CONFIGS / "reyes_kelly_ideal.yaml"
FAST = [
    "simulation.horizon=1.5",
    "initial.q=[1.0, 0.2]",
    "interaction={kind: sine, amplitude: 30, frequency: 10}",
]


def test_a_fast_human_force_does_not_false_alarm():
    # the case: 30 N at 10 Hz (1885 N/s, within the declared 2000 N/s), far from
    # the paper's posture; the period's force mean and its rate bound keep it healthy
    s = fdi.simulate(fdi.load_config(REAL, FAST), "healthy", record=False).summary
    assert s.false_alarms == 0 and s.max_estimate_norm_before_fault == 0.0
    assert 0.5 < s.max_residual_over_threshold_before_fault < 1.0
    assert s.max_force_rate <= 2000.0
    # the zero-order hold with no rate bound, today's before: it false-alarms
    old = [
        "observer.force_hold=zero_order",
        "observer.uncertainty.force_rate=0.0",
        "observer.detection={kind: bound, floor: 1.0e-3}",
    ]
    s = fdi.simulate(fdi.load_config(REAL, [*FAST, *old]), "healthy", record=False).summary
    assert s.false_alarms > 0 and s.max_residual_over_threshold_before_fault > 1.0


def test_velocity_noise_is_in_the_bound_when_declared():
    # Panda's componentwise bounds are tight on its wrist: undeclared noise of 5e-3 rad/s
    # alarms within the first samples; declared (4 sigma) it is bounded
    noisy = ["simulation.horizon=1.0", "plant.velocity_noise_std=5.0e-3"]
    panda = CONFIGS / "panda.yaml"
    blind = fdi.simulate(fdi.load_config(panda, noisy), "healthy", record=False).summary
    assert blind.false_alarms > 0
    told = fdi.load_config(panda, [*noisy, "observer.uncertainty.velocity_noise=2.0e-2"])
    s = fdi.simulate(told, "healthy", record=False).summary
    assert s.false_alarms == 0 and s.max_residual_over_threshold_before_fault < 1.0


def test_healthy_runs_across_the_envelope_do_not_false_alarm():
    base = fdi.load_config(REAL, ["simulation.horizon=1.0"])
    robot = base.robot.build()
    forces = [
        Sine(np.array([30.0, -20.0]), 10.0),
        Sine(np.array([-30.0, 30.0]), 6.0),
        Ramp(np.array([30.0, -30.0]), 0.3, 0.02),
        Tanh(np.array([30.0, 30.0]), 60.0),
        Hand(np.full(2, 800.0), np.full(2, 40.0), np.array([0.02, -0.02])),
    ]
    postures = [[-0.5, 1.5], [0.8, -0.6], [-0.9, 2.4]]
    configs = [
        dataclasses.replace(vary(base, q0=np.array(q), robot=robot), interaction=f)
        for q in postures
        for f in forces
    ]
    summaries = [r.summary for r in simulate_batch(configs, "healthy")]
    assert all(s.false_alarms == 0 for s in summaries)
    assert max(s.max_residual_over_threshold_before_fault for s in summaries) < 1.0
    assert max(s.max_force_rate for s in summaries) <= 2000.0


def test_the_papers_fault_is_still_detected_within_10_ms():
    s = fdi.simulate(fdi.load_config(REAL, ["simulation.horizon=2.5"]), "fault").summary
    assert s.detected and s.detection_delay <= 0.010 and s.isolated_axes == ["x", "y"]


@pytest.mark.parametrize("config", [REAL, CONFIGS / "ur5.yaml"], ids=["dead zone", "none"])
def test_identification_converges_as_dt_shrinks(config):
    # the adaptation stops at the dead zone's boundary instead of jumping past it, so w
    # tends to the continuous observer's as the period shrinks (the PI observer alone: the
    # momentum observer's gate holds the adaptation back until it accepts the bias)
    w = {}
    for dt in (1.0e-3, 2.5e-4):
        over = [
            "simulation.horizon=3.0",
            f"simulation.dt={dt}",
            "momentum_observer={enabled: false}",
        ]
        s = fdi.simulate(fdi.load_config(config, over), "fault", record=False).summary
        w[dt] = np.array(s.fault_estimate_final)
    assert np.abs(w[1.0e-3] - w[2.5e-4]).max() < 0.5  # [N]


def test_persistence_delays_the_alarm_by_its_samples():
    over = ["simulation.horizon=0.5", "fault.onset=0.3"]
    one = fdi.simulate(fdi.load_config(IDEAL, over), "fault", ideal=True).summary
    five = fdi.load_config(IDEAL, [*over, "observer.alarm.persistence=5"])
    late = fdi.simulate(five, "fault", ideal=True).summary
    assert late.detection_time == pytest.approx(one.detection_time + 4e-3, abs=1e-12)


def test_persistence_keeps_one_sample_outliers_from_the_alarm():
    # spikes of 500 N for one sample every 0.5 s: one sample over the threshold raises the
    # alarm, the gate opens and w learns the spike, which accommodation then makes worse
    # (docs/paper.md, "The alarm policy"); five samples in a row are needed with persistence
    # (the PI observer's policy alone; with the momentum observer, as shipped, a spike is
    # never a held sensor fault, and nothing is learned either: checked last)
    spikes = [
        "simulation.horizon=3.0",
        "fault={kind: spikes, onset: 1.0, value: 500.0, period: 0.5}",
    ]
    shipped = fdi.load_config(REAL, spikes)
    spikes.append("momentum_observer={enabled: false}")
    rms = lambda c: fdi.simulate(c, "accommodated", record=False).summary  # noqa: E731
    blind = rms(fdi.load_config(REAL, spikes))
    careful = rms(fdi.load_config(REAL, [*spikes, "observer.alarm.persistence=5"]))
    unharmed = fdi.simulate(fdi.load_config(REAL, spikes), "fault", record=False).summary
    assert (
        blind.detected
        and blind.impedance_error_rms_after_fault > 3 * unharmed.impedance_error_rms_after_fault
    )
    assert not careful.detected and careful.max_estimate_norm_before_fault == 0.0
    assert careful.impedance_error_rms_after_fault == pytest.approx(
        unharmed.impedance_error_rms_after_fault, rel=1e-12
    )
    guarded = rms(shipped)
    assert guarded.fault_estimate_final == [0.0, 0.0] and guarded.diagnosis != "sensor_fault"


def test_settled_accommodation_waits_for_a_still_estimate():
    settle = ["accommodation.settle={window: 0.05, tolerance: 0.2}"]
    bias = ["simulation.horizon=4.0"]
    slow = fdi.simulate(fdi.load_config(REAL, [*bias, *settle]), "accommodated")
    s = slow.series
    start = s["t"][np.argmax(s["accommodating"])]
    # it starts once w moved less than 0.2 N over a window, after the alarm, and holds the
    # value w had then until w settles elsewhere
    assert slow.summary.detection_time < start < slow.summary.detection_time + 0.5
    on = s["accommodating"]
    changes = np.flatnonzero(np.any(np.diff(s["w_used"][on], axis=0) != 0, axis=1))
    assert len(changes) < on.sum() / 10  # piecewise constant, not following w
    none = fdi.simulate(fdi.load_config(REAL, bias), "fault", record=False).summary
    assert (
        slow.summary.impedance_error_rms_after_fault
        < 0.4 * none.impedance_error_rms_after_fault  # 0.31 measured
    )


def test_the_minimum_detectable_bias_brackets_detection():
    cfg = fdi.load_config(REAL)
    d = np.array([[10.0, 8.0]])
    a = fdi.minimum_detectable_bias(cfg, d, tolerance=0.02)[0]
    assert 0.5 < a < np.hypot(10.0, 8.0)  # the paper's fault is well above it
    u = d[0] / np.linalg.norm(d[0])
    short = dataclasses.replace(cfg.simulation, horizon=cfg.fault.onset + 0.2)
    runs = [
        dataclasses.replace(cfg, simulation=short, fault=Bias(cfg.fault.onset, k * a * u))
        for k in (0.9, 1.0)
    ]
    below, at = (r.summary for r in simulate_batch(runs, "fault"))
    assert at.detected and not below.detected
