"""Campaigns end to end: 1000 runs x 3 scenarios of 10 s per arm, on a LocalCluster.

    python benchmarks/campaign.py [--runs 1000] [--workers 2] [--arms reyes_kelly panda]
        [--set plant.integrator=semi_implicit ...]

For each arm: a campaign of --runs runs around its shipped config (posture within 0.1 rad
of the shipped one, fault value 0.5 to 1.5 times the shipped one per axis), every run in
the healthy, fault and accommodated scenarios, from a fresh output folder. Reported: the
wall time from the spec to report.json and figures, simulations per second, and where it
went: starting the cluster; the task phase, with the share of it the workers were busy
(drawing configs and simulating, each worker's kernel-cache load included; the rest is
scheduling, transfer, and the tail where one worker waits for the other); writing the
chunks (in the client, while the workers run); stopping the cluster; and the final merge,
report and figures.

Side by side, in the same process: the same runs (the campaign's own configs, every
scenario) as one ``simulate_batch`` on the compiled engine's threads, with no dask, no
rows and no files: what the engine allows. The ratio of the two walls is the campaign's
whole overhead. The kernel cache must be warm (run any fdi-sim first): a cold one
compiles in each worker.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import fdi
from fdi.campaign.spec import load_campaign
from fdi.sim.batch import simulate_batch

ROOT = Path(__file__).resolve().parents[1]


def spec_text(arm: str, runs: int, fixed: list[str]) -> str:
    cfg = fdi.load_config(ROOT / "configs" / f"{arm}.yaml")
    robot = cfg.robot.build()
    q0 = np.array(robot.difference(robot.neutral(), cfg.simulation.q0))
    f = np.asarray(cfg.fault.value, dtype=float)
    lo, hi = np.minimum(0.5 * f, 1.5 * f), np.maximum(0.5 * f, 1.5 * f)
    pairs = [item.split("=", 1) for item in fixed]
    fixed_block = "set:\n" + "".join(f"  {k}: {v}\n" for k, v in pairs) if pairs else ""
    return f"""{fixed_block}
base: {ROOT / "configs" / f"{arm}.yaml"}
runs: {runs}
seed: 0
chunk: 10
vary:
  initial.q: {{uniform: [{(q0 - 0.1).tolist()}, {(q0 + 0.1).tolist()}]}}
  fault.value: {{uniform: [{lo.tolist()}, {hi.tolist()}]}}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    print(
        "| arm | runs x scenarios | wall [s] | simulations/s | cluster start [s] | task phase [s] "
        "| workers busy in it | of which drawing configs | writing chunks (overlapped) [s] "
        "| cluster stop [s] | merge, report, figures [s] | engine alone [s] | campaign / engine |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for arm in args.arms:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{arm}.yaml"
            path.write_text(spec_text(arm, args.runs, args.set))
            spec = load_campaign(path)
            # load the compiled loop outside the timing, as the campaign's workers do
            simulate_batch([spec.config(0)[0]] * 2, "fault", workers=args.workers)
            t0 = time.perf_counter()
            configs = [spec.config(i)[0] for i in range(spec.runs) for _ in spec.scenarios]
            names = list(spec.scenarios) * spec.runs
            simulate_batch(configs, names, workers=args.workers)
            alone = time.perf_counter() - t0
            del configs
            res = fdi.campaign(path, Path(tmp) / "out", workers=args.workers)
        t = res.timings
        busy = (t["expand"] + t["simulate"]) / (t["tasks"] * t["workers"])
        print(
            f"| {arm} | {args.runs} x 3 | {t['wall']:.1f} | {res.report['rows'] / t['wall']:.1f} "
            f"| {t['cluster_start']:.1f} | {t['tasks']:.1f} | {100 * busy:.1f} % "
            f"| {100 * t['expand'] / (t['expand'] + t['simulate']):.2f} % | {t['write']:.1f} "
            f"| {t['cluster_stop']:.1f} | {t['finalize']:.1f} | {alone:.1f} "
            f"| {t['wall'] / alone:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
