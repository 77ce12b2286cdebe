"""One contract per registry of kinds: every kind parses, refuses another kind's keys,
runs a short finite closed loop, and meets one physical expectation of its own."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml

import fdi
from fdi.config.experiment import parse_config
from fdi.control.potentials import POTENTIALS
from fdi.control.trajectory import TRAJECTORIES
from fdi.core.kinds import Dims
from fdi.core.schema import Section
from fdi.io.yaml import apply_override
from fdi.observers.projection import PROJECTIONS
from fdi.observers.thresholds import THRESHOLDS
from fdi.world.faults import FAULTS
from fdi.world.interaction import INTERACTIONS

from .conftest import CONFIGS, assert_close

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
    # sets smaller than the fault [10, 8] N, so that the projection is what holds w
    ("observer.projection", "box"): {"lower": -4.0, "upper": 4.0},
    ("observer.projection", "ball"): {"radius": 4.0},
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
    if foreign:
        stray = foreign[0]
        message = f"{section}.{stray}: not used by kind {kind!r}; its keys are: " + (
            ", ".join(reg[kind].keys) or "none"
        )
    else:
        # this kind has every key of its section, so a stray key is an unknown one
        stray = "zzz"
        valid = ", ".join(sorted({"kind", *own}))
        message = f"{section}.{stray}: unknown key (valid keys: {valid})"
    bad = {**data, stray: 1.0}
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
        assert_close(ft[after], np.broadcast_to(f.value, ft[after].shape), rtol=0.0, atol=1e-12)
    elif kind == "drift":
        k = np.flatnonzero(np.isclose(t, 0.15))[0]  # halfway through the drift
        assert_close(ft[k], 0.5 * f.value, rtol=0.0, atol=1e-12)
        assert_close(
            ft[t >= 0.2], np.broadcast_to(f.value, ft[t >= 0.2].shape), rtol=1e-7, atol=0.0
        )
    elif kind == "gain":
        assert_close(fm[after], 1.5 * fs[after], rtol=1e-12, atol=0.0)
    elif kind == "stuck":
        np.testing.assert_array_equal(fm[after], np.broadcast_to(fs[after][0], fm[after].shape))
    elif kind == "spikes":
        hits = t[np.abs(ft).max(axis=1) > 0]
        assert_close(hits, [0.1, 0.15, 0.2, 0.25, 0.3], rtol=0.0, atol=1e-9)
    elif kind == "noise":
        assert_close(ft[after].std(axis=0), [2.0, 3.0], rtol=0.15, atol=0.0)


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
        assert_close(f, expected[kind](), rtol=1e-12, atol=1e-12)
        return
    # the hand: f = K (p - anchor) + D dp, with the anchor offset from the start
    robot = cfg.robot.build()
    anchor = s["p"][0] + np.array([0.01, -0.02])
    for k in (0, 50, 150, 299):
        dp = robot.jacobian(s["q"][k]) @ s["v"][k]
        assert_close(f[k], 300.0 * (s["p"][k] - anchor) + 20.0 * dp, rtol=0.0, atol=1e-9)
    assert np.abs(f).max() > 1.0  # the hand pulled


def _check_trajectory(kind, s, cfg):
    t, pd = s["t"], s["p_d"]
    p0 = s["p"][0]
    if kind == "hold":
        assert_close(pd, np.broadcast_to(p0 + [0.01, 0.0], pd.shape), rtol=0.0, atol=1e-15)
    elif kind == "sine":
        expected = p0 + np.outer(np.sin(2 * np.pi * t), [0.01, 0.005])
        assert_close(pd, expected, rtol=0.0, atol=1e-15)
    else:
        center = p0 + np.array([-0.02, 0.0])
        assert_close(np.linalg.norm(pd - center, axis=1), 0.02, rtol=0.0, atol=1e-15)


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
    # the estimate reaches the set's border and stays on it: without the projection it
    # would go on towards the fault [10, 8] N (7.1 N within this horizon with a 20 N set)
    w = s["w"]
    size = np.abs(w).max(axis=1) if kind == "box" else np.linalg.norm(w, axis=1)
    assert size.max() <= 4.0 * (1 + 1e-12)
    assert_close(size[-1], 4.0, rtol=1e-12, atol=0.0)


def _check_potential(kind, s, cfg):
    pot, Kp = cfg.controller.potential, cfg.controller.Kp
    rng = np.random.default_rng(50)
    for xi in rng.normal(0.0, 0.05, (50, 2)):
        g = pot.gradient(Kp, xi)
        assert pot.value(Kp, xi) > 0 and xi @ g > 0  # the conditions of Section 3
        e = 1e-7
        num = [(pot.value(Kp, xi + e * d) - pot.value(Kp, xi - e * d)) / (2 * e) for d in np.eye(2)]
        assert_close(num, g, rtol=1e-5, atol=1e-6)
        if kind == "quadratic":
            assert_close(g, Kp @ xi, rtol=1e-14, atol=0.0)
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


def _kernel_call(section: str, kind, code: int) -> np.ndarray:
    """The concept's kernel once, on the kind's parameters, with ``code`` as its branch; the
    output it wrote (after any fault's onset, in motion)."""
    from fdi.control.potentials import potential_gradient
    from fdi.control.trajectory import reference
    from fdi.observers.projection import project
    from fdi.observers.thresholds import threshold_advance, threshold_value
    from fdi.world.faults import fault_reading
    from fdi.world.interaction import interaction_force

    m, t = 2, 0.2
    p0, dp = np.array([0.3, -0.6]), np.array([0.05, -0.02])
    out = np.zeros(m)
    if section == "fault":
        held, noise = np.zeros(m + 1), np.ones((1, m))
        fault_reading(code, kind.params(), held, t, 1e-3, np.array([3.0, 4.0]), noise, 0, out)
    elif section == "interaction":
        interaction_force(code, kind.params(p0), t, p0 + 0.01, dp, out)
    elif section == "trajectory":
        d, dd, R = np.zeros(m), np.zeros(m), np.zeros((3, 3))
        reference(code, kind.params(p0, np.eye(3), np.zeros((0, 2), int)), t, out, d, dd, R)
        out = np.concatenate([out, d, dd])
    elif section == "observer.detection":
        eps, eta = np.full(4, 0.01), np.full(4, 0.5)
        ones = np.full(4, 0.9)
        threshold_advance(code, kind.params(), eps, eta, ones, 0.01 * ones, dp, 0.9, 0.01)
        out = np.array([threshold_value(code, kind.params(), eps, np.zeros(4), eta, 1.0)])
    elif section == "observer.projection":
        out = np.array([30.0, -40.0])
        project(code, kind.params(), out)
    else:
        potential_gradient(code, kind.params(np.diag([2.0, 3.0])), np.array([0.1, -0.05]), out)
    return out


@pytest.mark.parametrize("section", sorted(REGISTRIES))
def test_every_kind_has_its_kernel_branch_and_no_other_code_has_one(section):
    # dm_control's habit: no declaration without the code behind it. Each registered kind's
    # code runs its branch (finite output); a code no kind has is refused by the kernel
    reg = REGISTRIES[section]
    kinds = {
        cls.kind: reg.parse(
            Section({"kind": cls.kind, **EXAMPLES[(section, cls.kind)]}, section), DIMS
        )
        for cls in reg
    }
    for name, kind in kinds.items():
        out = _kernel_call(section, kind, kind.code)
        assert np.all(np.isfinite(out)), (section, name)
    unused = max(cls.code for cls in reg) + 1
    some = next(iter(kinds.values()))
    with pytest.raises(ValueError, match="unknown"):
        _kernel_call(section, some, unused)
