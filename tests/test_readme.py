"""The README's Python example runs as written, from the repository root."""

from __future__ import annotations

import re

import pytest

from .conftest import ROOT, assert_close


def test_readme_python_example_runs(monkeypatch, capsys):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    monkeypatch.chdir(ROOT)
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    estimate = namespace["estimate"]
    # at rest under gravity compensation nothing is unexplained: xhat tracks x exactly
    assert estimate.alarm is False and estimate.valid and estimate.residual < 1e-12
    detection_time, _w = capsys.readouterr().out.splitlines()[0].split(" ", 1)
    assert 2.0 < float(detection_time) < 2.2


def test_arms_worked_example_runs_and_gives_the_documented_numbers():
    import numpy as np

    text = (ROOT / "docs" / "arms.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    ns: dict[str, object] = {}
    exec(compile(blocks[0], "docs/arms.md", "exec"), ns)
    robot, post, lam, G = ns["robot"], ns["post"], ns["lam"], ns["G"]
    n = robot.nv
    assert post.sigma_min == pytest.approx(0.322, abs=5e-4)
    assert_close(lam[n:], [300, 300, 1339, 1213, 300, 313], rtol=0.0, atol=1.0)  # as printed
    # the Lambda rule: lambda_i = minimum max(1, |b_i|^2 / median |b_j|^2), b_i rows of M^-1 J^T
    T = robot.terms(post.q, np.zeros(n))
    b2 = np.sum((T.Minv @ T.J.T) ** 2, axis=1)
    assert_close(lam[n:], 300.0 * np.maximum(1.0, b2 / np.median(b2)), rtol=1e-12, atol=0.0)
    tc = ns["implied_time_constants"](robot, post.q, lam[n:], G)
    # Gamma = (S + rho s_max I)^-1 / tau shares S's eigenvectors: each direction settles with
    # tau (s_i + rho s_max) / s_i (tau = 0.01 s, rho = 0.05)
    s = np.linalg.eigvalsh(ns["estimation_sensitivity"](robot, post.q, lam[n:]))
    assert_close(tc, np.sort(0.01 * (s + 0.05 * s.max()) / s)[::-1], rtol=1e-9, atol=0.0)
    assert_close(tc, [0.0109, 0.0107, 0.0105], rtol=0.0, atol=1e-4)  # as docs/arms.md says
    tau_c, u = ns["tau_c"], ns["u"]
    f = robot.force_equivalent(post.q, tau_c, u)
    assert f == pytest.approx(2.69, abs=5e-3)
    assert np.max(np.abs(T.J.T @ (f * u)) / tau_c) == pytest.approx(1.0, rel=1e-12)  # on the bound
    g = ns["design_null_space"](robot, post.q, tau_c)
    assert (g.stiffness, g.damping) == (2500.0, 100.0)
    assert g.deviation == pytest.approx(0.063, abs=5e-4)
