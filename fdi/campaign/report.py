"""A campaign's aggregates, each with its 95 % confidence interval (report.json).

Rates use the Wilson score interval (sound at 0 or n events, unlike the normal one);
percentiles use the distribution-free interval between two order statistics, chosen from
the binomial distribution of how many samples fall below the true percentile.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import binom

from .spec import FAULTY, CampaignSpec

__all__ = ["campaign_report", "percentiles", "rate", "wilson"]

Z95 = 1.959963984540054  # the standard normal's 97.5 % point


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a rate of k events in n trials (n > 0)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact at the ends, not rounded off
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def rate(k: int, n: int) -> dict[str, Any]:
    """``{value, ci95, k, n}``; value and ci95 are None when there is no trial."""
    if n == 0:
        return {"value": None, "ci95": None, "k": 0, "n": 0}
    return {"value": k / n, "ci95": list(wilson(k, n)), "k": int(k), "n": int(n)}


def percentiles(
    samples: Sequence[float], ps: Sequence[float] = (50, 90, 95, 99), level: float = 0.95
) -> dict[str, Any]:
    """Percentiles of the samples, each with the order-statistic interval that covers the
    true percentile with probability >= level (None on a side the sample cannot bound)."""
    x = np.sort(np.asarray([s for s in samples if s is not None], dtype=float))
    n = x.size
    out: dict[str, Any] = {"n": int(n)}
    if n == 0:
        return out
    alpha = 1.0 - level
    for p in ps:
        q = p / 100.0
        # 1-based order statistics l < u with P(l <= B < u) >= level, B ~ Binomial(n, q)
        lo = int(binom.ppf(alpha / 2, n, q))
        hi = int(binom.ppf(1 - alpha / 2, n, q)) + 1
        ci = [float(x[lo - 1]) if lo >= 1 else None, float(x[hi - 1]) if hi <= n else None]
        out[f"p{p:g}"] = {"value": float(np.percentile(x, p)), "ci95": ci}
    out["max"] = float(x[-1])
    return out


def _of(rows: list[dict[str, Any]], scenarios: Sequence[str]) -> list[dict[str, Any]]:
    return [r for r in rows if r["scenario"] in scenarios and r["error"] is None]


def _diagnosis(rows: list[dict[str, Any]]) -> dict[str, Any]:
    healthy = _of(rows, ("healthy",))
    faulty = _of(rows, FAULTY)
    armed = [r for r in faulty if r["false_alarms"] == 0]  # no alarm latched before onset
    detected = [r for r in faulty if r["detected"]]
    isolation = [r for r in detected if r["isolation_correct"] is not None]
    return {
        "false_alarm_rate": rate(sum(r["false_alarms"] > 0 for r in healthy), len(healthy)),
        "false_alarm_rate_before_onset": rate(
            sum(r["false_alarms"] > 0 for r in faulty), len(faulty)
        ),
        "missed_detection_rate": rate(sum(not r["detected"] for r in armed), len(armed)),
        "detection_delay_s": percentiles([r["detection_delay"] for r in detected]),
        "isolation_accuracy": rate(
            sum(bool(r["isolation_correct"]) for r in isolation), len(isolation)
        ),
        "identification_error_N": percentiles([r["identification_error_final"] for r in detected]),
    }


def campaign_report(
    rows: list[dict[str, Any]],
    spec: CampaignSpec,
    *,
    complete: bool,
    detect: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """report.json from the runs table's rows (and the detectability table's)."""
    ok = [r for r in rows if r["error"] is None]
    failed = [r for r in rows if r["error"] is not None]
    acc = _of(rows, ("accommodated",))
    report: dict[str, Any] = {
        "campaign": spec.name,
        "spec": spec.path,
        "base": spec.base_path,
        "complete": complete,
        "runs": spec.runs,
        "runs_finished": len({r["run"] for r in rows}),
        "rows": len(rows),
        "failed_rows": len(failed),
        "failed_runs": len({r["run"] for r in failed}),
        "scenarios": list(spec.scenarios),
        **_diagnosis(rows),
        "accommodation_benefit": percentiles([r["accommodation_benefit"] for r in acc]),
        "joint_limit_violations": rate(sum(r["joint_limit_violations"] > 0 for r in ok), len(ok)),
        "by_scenario": {s: _scenario(rows, s) for s in spec.scenarios},
        "confidence": "95 %: Wilson score intervals for rates; order-statistic intervals "
        "for percentiles (None where the sample cannot bound a side)",
        "definitions": {
            "false_alarm_rate": "healthy runs with an alarm",
            "false_alarm_rate_before_onset": "faulty runs with an alarm before the onset",
            "missed_detection_rate": "faulty runs without an alarm before the onset that "
            "are not detected by the end",
            "isolation_accuracy": "detected runs whose isolated axes are exactly those "
            "where the fault exceeds observer.isolation",
            "accommodation_benefit": "rms impedance error after onset, fault run over "
            "accommodated run, per run index",
        },
    }
    if detect is not None:
        report["detectability"] = _detectability(detect, spec)
    return report


def _scenario(rows: list[dict[str, Any]], scenario: str) -> dict[str, Any]:
    mine = [r for r in rows if r["scenario"] == scenario]
    ok = [r for r in mine if r["error"] is None]
    out: dict[str, Any] = {
        "rows": len(mine),
        "failed": len(mine) - len(ok),
        "false_alarms": rate(sum(r["false_alarms"] > 0 for r in ok), len(ok)),
    }
    if scenario in FAULTY:
        armed = [r for r in ok if r["false_alarms"] == 0]
        out["missed_detection_rate"] = rate(sum(not r["detected"] for r in armed), len(armed))
        out["identification_error_N"] = percentiles(
            [r["identification_error_final"] for r in ok if r["detected"]], ps=(50, 90)
        )
    out["impedance_error_rms_after_fault_m"] = percentiles(
        [r["impedance_error_rms_after_fault"] for r in ok], ps=(50, 90)
    )
    return out


def _detectability(detect: list[dict[str, Any]], spec: CampaignSpec) -> dict[str, Any]:
    assert spec.detectability is not None
    out = []
    for i, d in enumerate(spec.detectability.directions):
        mine = [r for r in detect if r["direction"] == i and r["error"] is None]
        finite = [r["minimum_detectable_bias"] for r in mine]
        out.append(
            {
                "direction": [float(x) for x in d],
                "postures": len(mine),
                "undetectable_postures": rate(
                    sum(not math.isfinite(b) for b in finite), len(finite)
                ),
                "minimum_detectable_bias_N": percentiles(
                    [b for b in finite if math.isfinite(b)], ps=(10, 50, 90)
                ),
            }
        )
    return {
        "window_s": spec.detectability.window,
        "max_bias_N": spec.detectability.max_bias,
        "directions": out,
    }
