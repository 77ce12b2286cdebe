"""The series schema is the one source of the recording, the files and docs/series.md."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fdi
from fdi.core.series import SERIES, column_names, layout
from fdi.logs.diagnosis import DIAGNOSIS_SERIES

from .conftest import ROOT


@pytest.mark.parametrize(
    ("heading", "declared"),
    [("# Output series", SERIES), ("## Diagnosis series", DIAGNOSIS_SERIES)],
    ids=["run", "diagnosis"],
)
def test_docs_list_exactly_the_recorded_series_with_their_units(heading, declared):
    text = (ROOT / "docs" / "series.md").read_text()
    section = text.split(heading)[1].split("\n## ")[0]
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \|", section, flags=re.M)
    documented = {name: unit.strip() for name, _, unit in rows}
    assert list(documented) == [s.name for s in declared]
    for s in declared:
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


def test_every_declared_series_varies_in_a_reference_run():
    # no declared series is dead weight: one run that exercises the whole loop (a moving
    # reference, noise, the momentum observer, a near-singular pass, the fault and its
    # accommodation) moves every one of them
    from fdi.config.experiment import load_config

    cfg = load_config(
        ROOT / "configs" / "reyes_kelly.yaml",
        [
            "simulation.horizon=1.0",
            "fault.onset=0.3",
            "trajectory={kind: sine, amplitude: [0.03, 0.02], frequency: 2.0}",
            "plant.force_noise_std=0.05",
            "plant.velocity_noise_std=1.0e-4",
            "controller.singularity.sigma_min=0.267",  # sigma_min(J) spans 0.261 to 0.273 m
            "momentum_observer={gain: 100.0}",
            # joint 2 swings within 1.61-1.70 rad of its upper limit: this margin holds
            # the observer over part of each swing (at_limit)
            "observer.joint_limits={enabled: true, margin: 1.65}",
        ],
    )
    s = fdi.simulate(cfg, "accommodated").series
    still = [x.name for x in SERIES if np.ptp(np.asarray(s[x.name], dtype=float)) == 0.0]
    assert still == []
