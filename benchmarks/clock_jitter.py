"""How the stamps' jitter eats the detection margin, and what ``log.clock: nominal`` gives
back: a healthy run of each arm's shipped config (4 s) written as a log by fdi, its stamps
jittered uniformly by +-J, diagnosed by fdi-diagnose with ``log.clock: stamps`` and with
``nominal``. Reports the healthy part's worst residual/threshold ratio (an alarm at 1) and
whether the healthy log raised a false alarm. Run from benchmarks/:

    python clock_jitter.py [--arms reyes_kelly panda] [--jitter 0 50 100 200]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

import fdi

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda"])
    ap.add_argument("--jitter", nargs="+", type=float, default=[0.0, 50.0, 100.0, 200.0])
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    print(f"{'arm':<12} {'jitter [us]':>11} {'stamps ratio':>13} {'alarm':>6} "
          f"{'nominal ratio':>14} {'alarm':>6}")  # fmt: skip
    for arm in args.arms:
        config = ROOT / "configs" / f"{arm}.yaml"
        cfg = fdi.load_config(config, ["simulation.horizon=4.0"])
        robot = cfg.robot.build()
        log = fdi.from_series(robot, fdi.simulate(cfg, "healthy").series, arm)
        rng = np.random.default_rng(0)
        for j in args.jitter:
            t = log.t + rng.uniform(-j * 1e-6, j * 1e-6, len(log.t))
            t[0] = log.t[0]
            path = fdi.write_log(tmp / f"{arm}_{j:g}.csv", robot, log._replace(t=t))
            row = []
            for clock in ("stamps", "nominal"):
                out = tmp / f"{arm}_{j:g}_{clock}"
                cmd = ["fdi-diagnose", str(path), "--config", str(config), "--out", str(out),
                       "--no-plots", "--set", f"log.clock={clock}"]  # fmt: skip
                subprocess.run(cmd, check=True, capture_output=True)
                s = json.loads((out / "summary.json").read_text())
                row.append((s["residual_ratio_max_before_alarm"], s["detected"]))
            (rs, ds), (rn, dn) = row
            print(f"{arm:<12} {j:>11g} {rs:>13.3f} {ds!s:>6} {rn:>14.3f} {dn!s:>6}")


if __name__ == "__main__":
    main()
