"""The README's Python example runs as written, from the repository root."""

from __future__ import annotations

import re

from .conftest import ROOT


def test_readme_python_example_runs(monkeypatch, capsys):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    monkeypatch.chdir(ROOT)
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    estimate = namespace["estimate"]
    assert estimate.alarm is False and estimate.residual == 0.0  # first sample: xhat = x
    detection_time, _w = capsys.readouterr().out.split(" ", 1)
    assert 2.0 < float(detection_time) < 2.2
