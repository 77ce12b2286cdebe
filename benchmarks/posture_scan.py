"""Robust detection on the paper's arm depends on the posture: scan initial postures.

    python benchmarks/posture_scan.py

For each initial posture of configs/reyes_kelly.yaml (Coulomb friction, 'bound' thresholds),
a 4 s healthy run and a 4 s faulty run: false alarms, the largest healthy residual over its
threshold, the detection delay and the final estimate. Coulomb friction opposes the motion
that the person's push causes; whether its residual adds to the fault's or cancels it sets
whether a threshold that never false-alarms can see the fault (docs/paper.md).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

import fdi

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "reyes_kelly.yaml"


def main() -> None:
    print(
        "| q0 [rad] | false alarms | max residual / threshold (healthy) | detection delay [ms] "
        "| w final [N] |"
    )
    print("|---|---|---|---|---|")
    for q1, q2 in itertools.product([-0.5, 0.0, 0.5, 1.0], [-1.5, -1.0, 1.0, 1.5, 2.0]):
        cfg = fdi.load_config(CONFIG, [f"initial.q=[{q1}, {q2}]", "simulation.horizon=4.0"])
        h = fdi.simulate(cfg, "healthy").summary
        f = fdi.simulate(cfg, "fault").summary
        delay = "not detected" if f.detection_delay is None else f"{1e3 * f.detection_delay:.0f}"
        w = np.round(f.fault_estimate_final, 2).tolist()
        print(
            f"| ({q1}, {q2}) | {h.false_alarms} "
            f"| {h.max_residual_over_threshold_before_fault:.2f} "
            f"| {delay} | {w} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
