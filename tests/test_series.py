"""The series schema is the one source of the recording, the files and docs/series.md."""

from __future__ import annotations

import re

import fdi
from fdi.series import SERIES, column_names, layout

from .conftest import ROOT


def test_docs_list_exactly_the_recorded_series_with_their_units():
    text = (ROOT / "docs" / "series.md").read_text()
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \|", text, flags=re.M)
    documented = {name: unit.strip() for name, _, unit in rows}
    assert list(documented) == [s.name for s in SERIES]
    for s in SERIES:
        assert documented[s.name] == (s.unit or "-"), s.name


def test_docs_list_exactly_the_summary_fields():
    text = (ROOT / "docs" / "series.md").read_text().split("## Summary")[1]
    keys = set()
    for cell in re.findall(r"^\| ([^|]+) \|", text, flags=re.M):
        keys |= set(re.findall(r"`(\w+)`", cell))
    assert keys == set(fdi.Summary.__dataclass_fields__)


def test_layout_and_column_names_agree():
    lay = layout(nq=9, n=6, m=3)
    names = column_names([f"c{i}" for i in range(9)], [f"j{i}" for i in range(6)], ["x", "y", "z"])
    assert len(names) == lay.columns
    assert names[lay.start[1] : lay.start[1] + 9] == [f"q_c{i}" for i in range(9)]
    assert names[lay.start[SERIES.index(next(s for s in SERIES if s.name == "w"))]] == "w_x"
