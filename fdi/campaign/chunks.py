"""What one task of a campaign does on its worker: draw the configs of a chunk of runs,
simulate them, and turn each result (or its failure) into a table row; or find the
minimum detectable bias at one posture of a detectability grid.

A chunk's runs (every scenario of every run index) go through the compiled engine one
after the other on the worker's one thread. A run that fails is a row with its error.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from typing import Any

import numpy as np

from .._version import __version__
from ..core.errors import FdiError
from ..io.yaml import set_key
from ..model.spec import RobotSpec
from ..sim.batch import simulate_batch
from ..sim.detectability import minimum_detectable_bias
from ..sim.experiment import Config
from ..sim.run import RunResult
from .spec import FAULTY, CampaignSpec
from .store import flatten, summary_columns

__all__ = ["detect_chunk", "error_text", "run_chunk"]


def error_text(exc: BaseException) -> str:
    """An exception as a row's error: an FdiError's own message, else its type and text."""
    return str(exc) if isinstance(exc, FdiError) else f"{type(exc).__name__}: {exc}"


@functools.lru_cache(maxsize=8)
def _axis_names(robot: RobotSpec) -> tuple[str, ...]:
    return tuple(robot.build().axis_names)  # once per arm, not once per row


def _row(
    spec: CampaignSpec,
    c: int,
    index: int,
    scenario: str,
    values: dict[str, Any],
    seed: int,
    cfg: Config | None,
    result: RunResult | None = None,
    error: str | None = None,
) -> dict[str, Any]:
    row: dict[str, Any] = {"run": index, "scenario": scenario, "chunk": c, "seed": seed}
    row.update(flatten(spec, values))
    value = getattr(cfg.fault, "value", None) if cfg is not None else None
    true_axes = None
    if value is not None and cfg is not None:
        names = _axis_names(cfg.robot)
        value = np.asarray(value, dtype=float)
        true_axes = [
            a for a, x in zip(names, value, strict=True) if abs(x) > cfg.observer.isolation
        ]
    row["fault_size"] = float(np.linalg.norm(value)) if value is not None else None
    row["true_axes"] = true_axes
    row["isolation_correct"] = None
    row["accommodation_benefit"] = None
    if result is not None:
        s = result.summary.to_dict()
        row.update(summary_columns(s))
        error = error or result.error
        if scenario in FAULTY and s["detected"] and true_axes is not None:
            row["isolation_correct"] = set(s["isolated_axes"]) == set(true_axes)
    row["error"] = error
    return row


def _simulate(jobs: list[tuple[int, str, Config]], ideal: bool) -> list[RunResult | str]:
    """The runs of a chunk as one batch on this thread; if building the batch fails, run by
    run, so that one bad run costs only its own row."""
    if not jobs:
        return []
    configs = [j[2] for j in jobs]
    scenarios = [j[1] for j in jobs]
    try:
        return list(simulate_batch(configs, scenarios, ideal=ideal, workers=1))
    except Exception:  # whichever run raised, the loop below finds it alone
        pass
    out: list[RunResult | str] = []
    for cfg, scenario in zip(configs, scenarios, strict=True):
        try:
            out.append(simulate_batch([cfg], scenario, ideal=ideal, workers=1)[0])
        except Exception as exc:  # a run's own failure is its row, never the chunk's
            out.append(error_text(exc))
    return out


def run_chunk(spec: CampaignSpec, c: int) -> dict[str, Any]:
    """Chunk c of the campaign: its rows, and the time spent drawing the configs and
    simulating [s]. Runs on a worker."""
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    jobs: list[tuple[int, str, Config]] = []
    drawn: dict[int, tuple[dict[str, Any], int, Config]] = {}
    for i in spec.chunk_runs(c):
        try:
            cfg, values, seed = spec.config(i)
        except Exception as exc:  # a drawn value the config refuses
            values, seed = spec.draw(i)
            err = error_text(exc)
            rows += [_row(spec, c, i, s, values, seed, None, error=err) for s in spec.scenarios]
            continue
        drawn[i] = (values, seed, cfg)
        jobs += [(i, s, cfg) for s in spec.scenarios]
    t1 = time.perf_counter()
    results = _simulate(jobs, spec.ideal)
    t2 = time.perf_counter()
    by_run: dict[int, dict[str, dict[str, Any]]] = {}
    for (i, s, cfg), res in zip(jobs, results, strict=True):
        values, seed, _ = drawn[i]
        if isinstance(res, str):
            row = _row(spec, c, i, s, values, seed, cfg, error=res)
        else:
            row = _row(spec, c, i, s, values, seed, cfg, res)
        by_run.setdefault(i, {})[s] = row
        rows.append(row)
    for pair in by_run.values():
        f, a = pair.get("fault"), pair.get("accommodated")
        if f and a and f["error"] is None and a["error"] is None:
            rf, ra = f["impedance_error_rms_after_fault"], a["impedance_error_rms_after_fault"]
            if rf is not None and ra:
                a["accommodation_benefit"] = rf / ra
    rows.sort(key=lambda r: (r["run"], spec.scenarios.index(r["scenario"])))
    return {
        "chunk": c,
        "rows": rows,
        "expand": t1 - t0,
        "simulate": t2 - t1,
        "version": __version__,
    }


def detect_chunk(spec: CampaignSpec, point: int) -> dict[str, Any]:
    """The minimum detectable bias along each direction at posture ``point`` of the
    initial.q grid. Runs on a worker."""
    det = spec.detectability
    assert det is not None
    grid = next(v for v in spec.vary if v.key == "initial.q")
    q = grid.options[point]
    t0 = time.perf_counter()
    error, sizes = None, np.full(len(det.directions), math.nan)
    try:
        data = copy.deepcopy(spec.base_data)
        set_key(data, "initial.q", q)
        cfg = spec.parse(data)
        sizes = minimum_detectable_bias(
            cfg,
            det.directions,
            window=det.window,
            max_bias=det.max_bias,
            tolerance=det.tolerance,
            workers=1,
        )
    except Exception as exc:
        error = error_text(exc)
    rows = [
        {
            "point": point,
            "q1": float(q[0]),
            "q2": float(q[1]),
            "direction": k,
            "direction_vector": [float(x) for x in d],
            "minimum_detectable_bias": float(sizes[k]),
            "error": error,
        }
        for k, d in enumerate(det.directions)
    ]
    t = time.perf_counter() - t0
    return {"chunk": point, "rows": rows, "expand": 0.0, "simulate": t, "version": __version__}
