"""Strict config validation: every error names the key path, the value and what was expected."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import fdi
from fdi.io.yaml import apply_override

from .conftest import CONFIGS

BASE = CONFIGS / "reyes_kelly.yaml"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    return path


def variant(tmp_path: Path, *assignments: str) -> Path:
    """The shipped config with ``key.path=yaml`` assignments applied, written beside tmp."""
    data = yaml.safe_load(BASE.read_text())
    data["robot"]["source"] = str((CONFIGS / data["robot"]["source"]).resolve())
    for a in assignments:
        apply_override(data, a)
    return write(tmp_path, yaml.safe_dump(data))


def test_shipped_config_carries_the_papers_values():
    cfg = fdi.load_config(BASE)
    assert (cfg.n, cfg.m) == (2, 2)
    np.testing.assert_array_equal(cfg.observer.Lambda, [450.0, 200.0, 250.0, 350.0])  # (29)
    np.testing.assert_array_equal(cfg.observer.Gamma, np.diag([18585.0, 10510.0]))  # (29)
    np.testing.assert_array_equal(cfg.fault.value, [10.0, 8.0])  # (28)
    assert cfg.fault.onset == 2.0
    np.testing.assert_array_equal(cfg.interaction.amplitude, [30.0, 30.0])
    assert cfg.interaction.rate == 0.2
    np.testing.assert_array_equal(cfg.plant.coulomb_positive, [7.170, 1.734])
    np.testing.assert_array_equal(cfg.plant.coulomb_negative, [8.049, 1.734])
    assert cfg.simulation.dt == 1.0e-3
    assert cfg.robot.gravity == (0.0, -9.81, 0.0)


def test_load_robot_from_config_equals_direct_load():
    a = fdi.load_robot(BASE)
    b = fdi.load_robot(
        Path(__file__).parents[1] / "robots" / "reyes_kelly.urdf",
        ee_frame="ee",
        task="xy",
        gravity=[0.0, -9.81, 0.0],
    )
    q, v = np.array([0.3, -0.7]), np.array([0.2, 0.1])
    Ta, Tb = a.terms(q, v), b.terms(q, v)
    for name in Ta._fields:  # gravity, task, friction and frame all reach every term
        np.testing.assert_array_equal(getattr(Ta, name), getattr(Tb, name), err_msg=name)
    # and the comparison can fail: a different gravity or task changes the terms
    c = fdi.load_robot(
        Path(__file__).parents[1] / "robots" / "reyes_kelly.urdf", ee_frame="ee", task="xy"
    )
    assert not np.array_equal(c.terms(q, v).g, Ta.g)
    with pytest.raises(fdi.ModelError, match="load_robot: task given with the config"):
        fdi.load_robot(BASE, task="x")
    with pytest.raises(fdi.ModelError, match="load_robot: viscous_friction given with"):
        fdi.load_robot(BASE, viscous_friction=0.1)


def test_matrix_forms_are_equivalent(tmp_path):
    forms = ["500.0", "[500.0, 500.0]", "[[500.0, 0.0], [0.0, 500.0]]"]
    mats = [
        fdi.load_config(variant(tmp_path, f"controller.impedance.stiffness={f}")).controller.Kd
        for f in forms
    ]
    for mat in mats:
        np.testing.assert_array_equal(mat, np.diag([500.0, 500.0]))


def test_config_is_frozen():
    cfg = fdi.load_config(BASE)
    with pytest.raises(AttributeError):
        cfg.n = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        cfg.observer.Lambda[0] = 1.0


@pytest.mark.parametrize(
    ("assignment", "message"),
    [
        ("observer.gama=1.0", "observer.gama: unknown key; did you mean 'gamma'?"),
        ("controler={}", "controler: unknown key; did you mean 'controller'?"),
        (
            "simulation.dt='1e-3'",
            "simulation.dt: got the string '1e-3', expected a number; YAML reads a number with an "
            "exponent as a string unless it has a decimal point and a signed exponent: write "
            "1.0e-3 or 1.0e+6, not 1e-3 or 1.0e6",
        ),
        ("observer.gamma='1.0e4'", "observer.gamma: got the string '1.0e4', expected a number"),
        (
            "observer.lambda=[450.0, 200.0, 250.0]",
            "observer.lambda: got [450.0, 200.0, 250.0], expected 4 diagonal entries, a 4x4 "
            "nested list or a scalar",
        ),
        (
            "observer.gamma=[[1.0, 2.0], [0.0, 1.0]]",
            "observer.gamma: got [[1.0, 2.0], [0.0, 1.0]], expected a symmetric matrix",
        ),
        (
            "controller.impedance.stiffness=[[1.0, 2.0], [2.0, 1.0]]",
            "controller.impedance.stiffness: got [[1.0, 2.0], [2.0, 1.0]] with smallest "
            "eigenvalue -1, expected a positive-definite matrix",
        ),
        (
            "controller.kp=[[5000.0, 1.0], [1.0, 5000.0]]",
            "controller.kp: got [[5000.0, 1.0], [1.0, 5000.0]], expected a diagonal matrix",
        ),
        (
            "controller.kv=-200.0",
            "controller.kv: got -200.0 with smallest eigenvalue -200, expected a "
            "positive-definite matrix",
        ),
        ("simulation.horizon=.nan", "simulation.horizon: got nan, expected a finite number"),
        ("fault.value=[10.0, .inf]", "fault.value[1]: got inf, expected a finite number"),
        (
            "fault.kind=yes",
            "fault.kind: got True (YAML reads yes/no/on/off as booleans), expected one of bias, "
            "drift, gain, stuck, spikes, noise",
        ),
        (
            "fault.kind=bais",
            "fault.kind: got 'bais', expected one of bias, drift, gain, stuck, "
            "spikes, noise; did you mean 'bias'?",
        ),
        ("fault.scale=2.0", "fault.scale: not used by kind 'bias'; its keys are: onset, value"),
        ("initial.q=[0.1]", "initial.q: got [0.1], expected a list of 2 numbers"),
        (
            "plant.coulomb.positive=[-1.0, 1.0]",
            "plant.coulomb.positive[0]: got -1.0, expected a number >= 0",
        ),
        ("plant.substeps=0", "plant.substeps: got 0, expected an integer >= 1"),
        (
            "observer.projection={kind: box, lower: 1.0, upper: 5.0}",
            "observer.projection.lower: the box [[1.0, 1.0], [5.0, 5.0]] must contain 0",
        ),
        (
            "accommodation.correct_feedforward=maybe",
            "accommodation.correct_feedforward: got 'maybe', expected true or false",
        ),
        ("robot.task=xyz", "robot: task: 'xyz' has m=3 axes but the arm has only nv=2 joints"),
        ("plant.substeps=many", "plant.substeps: got 'many', expected an integer >= 1"),
        (
            "observer.force_hold=second",
            "observer.force_hold: got 'second', expected one of zero_order, first_order",
        ),
        (
            "observer.alarm.persistence=0",
            "observer.alarm.persistence: got 0, expected an integer >= 1",
        ),
        (
            "observer.gamma={time_constant: 0.0001}",
            "observer.gamma.time_constant: got 0.0001, expected at least 1 / min(lambda_v) = ",
        ),
        (
            "observer.lambda={minimum: -1.0}",
            "observer.lambda.minimum: got -1.0, expected a number > 0",
        ),
        (
            "robot.viscous_friction=[1.0]",
            "robot: viscous_friction: got [1.0], expected a number or nv=2 numbers",
        ),
        (
            "plant.velocity_noise_std=[-1.0, 0.0]",
            "plant.velocity_noise_std[0]: got -1.0, expected a number >= 0",
        ),
        (
            "trajectory={kind: circle, radius: 0.1}",
            "trajectory.frequency: missing, a value is required",
        ),
        (
            "interaction={kind: hand, stiffness: 1.0, damping: 1.0}",
            "interaction.offset: missing, a value is required",
        ),
        (
            "observer.dead_zone={kind: bound, test: both}",
            "observer.dead_zone.test: got 'both', expected one of norm, componentwise",
        ),
        (
            "observer.projection={kind: ball, radius: 0.0}",
            "observer.projection.radius: got 0.0, expected a number > 0",
        ),
        ("output.plots=1", "output.plots: got 1, expected true or false"),
        ("fault.kind=drfit", "fault.kind: got 'drfit', expected one of bias, drift, gain, stuck"),
    ],
)
def test_bad_values_name_key_value_and_expectation(tmp_path, assignment, message):
    with pytest.raises(fdi.ConfigError, match=re.escape(message)):
        fdi.load_config(variant(tmp_path, assignment))


def test_missing_required_key(tmp_path):
    data = yaml.safe_load(BASE.read_text())
    data["robot"]["source"] = str((CONFIGS / data["robot"]["source"]).resolve())
    del data["controller"]["kp"]
    path = write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(
        fdi.ConfigError, match=re.escape("controller.kp: missing, a value is required")
    ):
        fdi.load_config(path)


def test_duplicate_keys_are_refused(tmp_path):
    text = BASE.read_text().replace("  seed: 0\n", "  seed: 0\n  seed: 1\n")
    with pytest.raises(fdi.ConfigError, match=r"duplicate key 'seed' at line \d+"):
        fdi.load_config(write(tmp_path, text))


def test_paper_threshold_needs_two_joints(tmp_path):
    path = variant(tmp_path, "observer.dead_zone={kind: paper, upsilon: 0.01}")
    assert fdi.load_config(path).observer.dead_zone.levels == (10.0, 9.8, 2.0, 0.0)  # Eq. (27)


def test_missing_config_file(tmp_path):
    with pytest.raises(fdi.ConfigError, match=r"config file not found: '.*nope\.yaml'"):
        fdi.load_config(tmp_path / "nope.yaml")


def test_bad_override_syntax():
    with pytest.raises(
        fdi.ConfigError, match=re.escape("--set: got 'observer', expected key.path=value")
    ):
        apply_override({}, "observer")


def test_relative_urdf_path_is_resolved_against_the_config_folder():
    cfg = fdi.load_config(BASE)
    assert Path(cfg.robot.source).is_absolute() and Path(cfg.robot.source).is_file()
