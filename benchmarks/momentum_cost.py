"""What the momentum observer and its diagnosis cost in the loop: each shipped config's
10 s fault scenario on the compiled engine, best of 3 (compilation excluded), with the
momentum observer as shipped and with ``momentum_observer: {enabled: false}``, side by
side in one process.

    python momentum_cost.py [--arms reyes_kelly panda ur5 kinova]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import fdi
from fdi.config.experiment import load_config

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def best_wall(cfg: fdi.Config, repeats: int = 3) -> float:
    fdi.simulate(cfg, "fault", record=False)  # compile (or load the cache) first
    return min(fdi.simulate(cfg, "fault", record=False).summary.wall_time_s for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda", "ur5", "kinova"])
    args = ap.parse_args()
    print("| arm | without: x real time | with: x real time | cost of the observer [us/step] |")
    print("|---|---|---|---|")
    for arm in args.arms:
        plain = load_config(CONFIGS / f"{arm}.yaml", ["momentum_observer={enabled: false}"])
        with_mo = load_config(CONFIGS / f"{arm}.yaml")
        steps = plain.simulation.steps
        a, b = best_wall(plain), best_wall(with_mo)
        horizon = plain.simulation.horizon
        print(f"| {arm} | {horizon / a:.1f} | {horizon / b:.1f} | {1e6 * (b - a) / steps:.1f} |")


if __name__ == "__main__":
    main()
