"""The README's Python example runs as written, from the repository root."""

from __future__ import annotations

import re

import pytest

from .conftest import ROOT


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


def test_arms_worked_example_runs_and_gives_the_documented_numbers(tmp_path, monkeypatch):
    import shutil

    import numpy as np

    from fdi.robot_data import robot_data_dir

    (tmp_path / "my_robots").mkdir()
    shutil.copy(robot_data_dir() / "ur_description/urdf/ur5_robot.urdf", tmp_path / "my_robots")
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "docs" / "arms.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2
    namespace: dict[str, object] = {}
    for block in blocks:
        code = "\n".join(
            line[3:] if line.startswith("   ") else line for line in block.splitlines()
        )
        exec(compile(code, "docs/arms.md", "exec"), namespace)
    T, lam, S = namespace["T"], namespace["lam"], namespace["S"]
    np.testing.assert_allclose(
        np.linalg.svd(T.J, compute_uv=False), [0.768, 0.627, 0.29], atol=5e-3
    )
    np.testing.assert_allclose(lam[6:], [358, 300, 1111, 300, 300, 358], atol=1.0)  # as printed
    # the Lambda rule: lambda_i = minimum max(1, |b_i|^2 / median |b_j|^2), b_i rows of M^-1 J^T
    b2 = np.sum((T.Minv @ T.J.T) ** 2, axis=1)
    np.testing.assert_allclose(lam[6:], 300.0 * np.maximum(1.0, b2 / np.median(b2)), rtol=1e-12)
    assert np.linalg.cond(S) == pytest.approx(3.8, abs=0.05)
    tc = namespace["implied_time_constants"](
        namespace["robot"], namespace["q0"], lam[6:], namespace["G"]
    )
    # Gamma = (S + rho s_max I)^-1 / tau shares S's eigenvectors: each direction settles with
    # tau (s_i + rho s_max) / s_i (tau = 0.01 s, rho = 0.05)
    s = np.linalg.eigvalsh(S)
    np.testing.assert_allclose(tc, np.sort(0.01 * (s + 0.05 * s.max()) / s)[::-1], rtol=1e-9)
    np.testing.assert_allclose(tc, [0.0119, 0.0113, 0.0105], atol=1e-4)  # as docs/arms.md says
