"""One contract per registry of kinds: every kind parses, refuses another kind's keys,
runs a short finite closed loop, and meets one physical expectation of its own."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml

import fdi
from fdi.config import apply_override, parse_config
from fdi.faults import FAULTS
from fdi.interaction import INTERACTIONS
from fdi.kinds import Dims
from fdi.potentials import POTENTIALS
from fdi.projection import PROJECTIONS
from fdi.schema import Section
from fdi.thresholds import THRESHOLDS
from fdi.trajectory import TRAJECTORIES

from .conftest import CONFIGS

REGISTRIES = {
    "fault": FAULTS,
    "interaction": INTERACTIONS,
    "trajectory": TRAJECTORIES,
    "observer.detection": THRESHOLDS,
    "observer.projection": PROJECTIONS,
    "controller.potential": POTENTIALS,
}
# a config section per kind, in the paper's units (its arm, m = 2)
EXAMPLES = {
    ("fault", "bias"): {"onset": 0.1, "value": [10.0, 8.0]},
    ("fault", "drift"): {"onset": 0.1, "value": [10.0, 8.0], "duration": 0.1},
    ("fault", "gain"): {"onset": 0.1, "scale": 1.5},
    ("fault", "stuck"): {"onset": 0.1},
    ("fault", "spikes"): {"onset": 0.1, "value": [100.0, 100.0], "period": 0.05},
    ("fault", "noise"): {"onset": 0.1, "std": [2.0, 3.0]},
    ("interaction", "none"): {},
    ("interaction", "tanh"): {"amplitude": 30.0, "rate": 0.2},
    ("interaction", "constant"): {"amplitude": [5.0, -3.0]},
    ("interaction", "step"): {"amplitude": [5.0, -3.0], "onset": 0.1},
    ("interaction", "ramp"): {"amplitude": [5.0, -3.0], "onset": 0.05, "duration": 0.1},
    ("interaction", "sine"): {"amplitude": [5.0, -3.0], "frequency": 3.0},
    ("interaction", "hand"): {"stiffness": 300.0, "damping": 20.0, "offset": [0.01, -0.02]},
    ("trajectory", "hold"): {"offset": [0.01, 0.0]},
    ("trajectory", "sine"): {"amplitude": [0.01, 0.005], "frequency": 1.0},
    ("trajectory", "circle"): {"radius": 0.02, "frequency": 0.5},
    ("observer.detection", "constant"): {"value": 0.05},
    ("observer.detection", "paper"): {"upsilon": 0.01},
    ("observer.detection", "bound"): {"floor": 1.0e-3},
    ("observer.projection", "box"): {"lower": -20.0, "upper": 20.0},
    ("observer.projection", "ball"): {"radius": 20.0},
    ("controller.potential", "quadratic"): {},
    ("controller.potential", "saturating"): {"saturation": 0.02},
}
DIMS = Dims(n=2, m=2, nq=2)
HORIZON = 0.3


def _config(section: str, kind: str, extra: dict | None = None):
    data = yaml.safe_load((CONFIGS / "reyes_kelly.yaml").read_text())
    data["robot"]["source"] = str((CONFIGS / data["robot"]["source"]).resolve())
    apply_override(data, f"simulation.horizon={HORIZON}")
    apply_override(data, "fault.onset=0.1")
    body = {"kind": kind, **EXAMPLES[(section, kind)], **(extra or {})}
    node = data
    *parents, last = section.split(".")
    for p in parents:
        node = node[p]
    node[last] = body
    return parse_config(data, name="kinds")


def test_every_kind_has_an_example():
    kinds = {(s, cls.kind) for s, reg in REGISTRIES.items() for cls in reg}
    assert kinds == set(EXAMPLES), kinds ^ set(EXAMPLES)


@pytest.mark.parametrize(("section", "kind"), sorted(EXAMPLES))
def test_parses_into_its_class_and_refuses_foreign_keys(section, kind):
    reg = REGISTRIES[section]
    data = {"kind": kind, **EXAMPLES[(section, kind)]}
    parsed = reg.parse(Section(dict(data), section), DIMS)
    assert type(parsed) is reg[kind] and parsed.kind == kind
    own = set(reg[kind].keys)
    foreign = sorted({k for cls in reg for k in cls.keys} - own)
    if not foreign:
        pytest.skip(f"no other {section} kind has a key {kind!r} lacks")
    bad = {**data, foreign[0]: 1.0}
    message = f"{section}.{foreign[0]}: not used by kind {kind!r}; its keys are: " + (
        ", ".join(reg[kind].keys) or "none"
    )
    with pytest.raises(fdi.ConfigError, match=re.escape(message)):
        reg.parse(Section(bad, section), DIMS)


@pytest.mark.parametrize("section", sorted(REGISTRIES))
def test_an_unknown_kind_is_refused_with_the_valid_ones(section):
    reg = REGISTRIES[section]
    with pytest.raises(fdi.ConfigError, match=rf"{section}\.kind: got 'nope', expected one of "):
        reg.parse(Section({"kind": "nope"}, section), DIMS)


def _check_fault(kind, s, cfg):
    t, ft, fm, fs = s["t"], s["fault_true"], s["f_measured"], s["f_measured"] - s["fault_true"]
    before, after = t < 0.1, t >= 0.1
    np.testing.assert_array_equal(ft[before], 0.0)
    f = cfg.fault
    if kind == "bias":
        np.testing.assert_allclose(ft[after], np.broadcast_to(f.value, ft[after].shape), atol=1e-12)
    elif kind == "drift":
        k = np.flatnonzero(np.isclose(t, 0.15))[0]  # halfway through the drift
        np.testing.assert_allclose(ft[k], 0.5 * f.value, atol=1e-12)
        np.testing.assert_allclose(ft[t >= 0.2], np.broadcast_to(f.value, ft[t >= 0.2].shape))
    elif kind == "gain":
        np.testing.assert_allclose(fm[after], 1.5 * fs[after], rtol=1e-12)
    elif kind == "stuck":
        np.testing.assert_array_equal(fm[after], np.broadcast_to(fs[after][0], fm[after].shape))
    elif kind == "spikes":
        hits = t[np.abs(ft).max(axis=1) > 0]
        np.testing.assert_allclose(hits, [0.1, 0.15, 0.2, 0.25, 0.3], atol=1e-9)
    elif kind == "noise":
        np.testing.assert_allclose(ft[after].std(axis=0), [2.0, 3.0], rtol=0.15)


def _check_interaction(kind, s, cfg):
    t, f = s["t"], s["f_true"]
    a = getattr(cfg.interaction, "amplitude", None)
    expected = {
        "none": lambda: np.zeros_like(f),
        "tanh": lambda: np.outer(np.tanh(0.2 * t), a),
        "constant": lambda: np.broadcast_to(a, f.shape),
        "step": lambda: np.outer(t >= 0.1, a),
        "ramp": lambda: np.outer(np.clip((t - 0.05) / 0.1, 0.0, 1.0), a),
        "sine": lambda: np.outer(np.sin(2 * np.pi * 3.0 * t), a),
    }
    if kind in expected:
        np.testing.assert_allclose(f, expected[kind](), rtol=1e-12, atol=1e-12)
        return
    # the hand: f = K (p - anchor) + D dp, with the anchor offset from the start
    robot = cfg.robot.build()
    anchor = s["p"][0] + np.array([0.01, -0.02])
    for k in (0, 50, 150, 299):
        dp = robot.jacobian(s["q"][k]) @ s["v"][k]
        np.testing.assert_allclose(f[k], 300.0 * (s["p"][k] - anchor) + 20.0 * dp, atol=1e-9)
    assert np.abs(f).max() > 1.0  # the hand pulled


def _check_trajectory(kind, s, cfg):
    t, pd = s["t"], s["p_d"]
    p0 = s["p"][0]
    if kind == "hold":
        np.testing.assert_allclose(pd, np.broadcast_to(p0 + [0.01, 0.0], pd.shape), atol=1e-15)
    elif kind == "sine":
        expected = p0 + np.outer(np.sin(2 * np.pi * t), [0.01, 0.005])
        np.testing.assert_allclose(pd, expected, atol=1e-15)
    else:
        center = p0 + np.array([-0.02, 0.0])
        np.testing.assert_allclose(np.linalg.norm(pd - center, axis=1), 0.02, atol=1e-15)


def _check_threshold(kind, s, cfg):
    if kind == "constant":
        np.testing.assert_array_equal(s["threshold"], 0.05)
    elif kind == "paper":
        # Eq. (25): epsilon rises toward an Eq. (27) level over lambda_m = 200
        assert s["threshold"][0] == 0.0 and 0.0 < s["threshold"].max() <= 10.0 / 200.0
    else:
        before = s["t"] < 0.1
        ratio = s["residual"][before] / s["threshold"][before]
        assert ratio.max() < 1.0


def _check_projection(kind, s, cfg):
    w = s["w"]
    if kind == "box":
        assert np.all(np.abs(w) <= 20.0)
    else:
        assert np.all(np.linalg.norm(w, axis=1) <= 20.0 * (1 + 1e-12))
    assert np.abs(w).max() > 1.0  # the fault was being identified


def _check_potential(kind, s, cfg):
    pot, Kp = cfg.controller.potential, cfg.controller.Kp
    rng = np.random.default_rng(50)
    for xi in rng.normal(0.0, 0.05, (50, 2)):
        g = pot.gradient(Kp, xi)
        assert pot.value(Kp, xi) > 0 and xi @ g > 0  # the conditions of Section 3
        e = 1e-7
        num = [(pot.value(Kp, xi + e * d) - pot.value(Kp, xi - e * d)) / (2 * e) for d in np.eye(2)]
        np.testing.assert_allclose(num, g, rtol=1e-5, atol=1e-6)
        if kind == "quadratic":
            np.testing.assert_allclose(g, Kp @ xi, rtol=1e-14)
        else:
            assert np.all(np.abs(g) <= np.diag(Kp) * 0.02)  # bounded by k s per axis
    assert pot.value(Kp, np.zeros(2)) == 0.0


CHECKS = {
    "fault": _check_fault,
    "interaction": _check_interaction,
    "trajectory": _check_trajectory,
    "observer.detection": _check_threshold,
    "observer.projection": _check_projection,
    "controller.potential": _check_potential,
}


@pytest.mark.parametrize(("section", "kind"), sorted(EXAMPLES))
def test_runs_finite_and_meets_its_expectation(section, kind):
    cfg = _config(section, kind)
    r = fdi.simulate(cfg, "fault" if section != "controller.potential" else "accommodated")
    assert r.completed and len(r.series["t"]) == round(HORIZON / 1e-3) + 1
    for key in ("q", "v", "tau", "w", "residual", "threshold", "xi_true"):
        assert np.all(np.isfinite(r.series[key])), key
    CHECKS[section](kind, r.series, cfg)
