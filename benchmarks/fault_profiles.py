"""Robustness: fault profiles outside the paper's additive model, on the paper's arm.

    python benchmarks/fault_profiles.py

Each row runs configs/reyes_kelly.yaml (Coulomb friction) with one fault profile, without and
with accommodation, and reports detection, the final estimate against the final true fault,
and the impedance error after the onset; then the same with each option of the alarm
policy: a persistence of 5 samples, and accommodation only with a settled estimate (a
50 ms window, 0.2 N).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import fdi

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "reyes_kelly.yaml"
PROFILES = {
    "bias [10, 8] N (Eq. 28)": "{kind: bias, onset: 2.0, value: [10.0, 8.0]}",
    "drift to [10, 8] N over 4 s": "{kind: drift, onset: 2.0, value: [10.0, 8.0], duration: 4.0}",
    "gain x1.3": "{kind: gain, onset: 2.0, scale: 1.3}",
    "stuck at onset": "{kind: stuck, onset: 2.0}",
    "spikes 500 N every 0.5 s": "{kind: spikes, onset: 2.0, value: 500.0, period: 0.5}",
    "noise 2 N": "{kind: noise, onset: 2.0, std: 2.0}",
}


POLICIES = {
    "": [],
    "persistence 5": ["observer.alarm.persistence=5"],
    "settled": ["accommodation.settle={window: 0.05, tolerance: 0.2}"],
}


def main() -> None:
    print(
        "| fault | policy | detected | delay [ms] | true fault at end [N] | w at end [N] "
        "| xi rms, fault [mm] | xi rms, accommodated [mm] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, fault in PROFILES.items():
        for policy, extra in POLICIES.items():
            cfg = fdi.load_config(CONFIG, [f"fault={fault}", *extra])
            f = fdi.simulate(cfg, "fault", record=False).summary
            a = fdi.simulate(cfg, "accommodated", record=False).summary
            delay = "-" if a.detection_delay is None else f"{1e3 * a.detection_delay:.0f}"
            print(
                f"| {name} | {policy or 'as shipped'} | {'yes' if a.detected else 'no'} | {delay} "
                f"| {np.round(a.fault_true_final, 2).tolist()} "
                f"| {np.round(a.fault_estimate_final, 2).tolist()} "
                f"| {1e3 * f.impedance_error_rms_after_fault:.2f} "
                f"| {1e3 * a.impedance_error_rms_after_fault:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
