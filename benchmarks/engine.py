"""The compiled engine against the reference engine and the closed-form floor, in one run.

    python benchmarks/engine.py [--runs 1000] [--repeat 3] [--arms reyes_kelly panda]

1. Each 10 s scenario of each arm's shipped config on both engines: the real-time factor
   (simulated time over wall time, compilation excluded, the best of --repeat) and the
   cost per 1 ms step. 2. The paper's loop written out in closed form and compiled
   (``benchmarks/floor.py``): the physical floor. 3. A batch of --runs ten-second runs per
   arm, each with its own posture, fault value, seed and scenario, timed from the base
   config to the last summary (building the runs included), on all cores.

Every figure is taken in this one process on this machine, so read the ratios.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from floor import run_floor

import fdi
from fdi.sim.batch import simulate_batch, vary
from fdi.sim.scenarios import execute
from fdi.sim.setup import build_run

ROOT = Path(__file__).resolve().parents[1]


def single(cfg: fdi.Config, robot: fdi.Robot, engine: str, repeat: int) -> dict[str, float]:
    """Best wall time [s] per scenario."""
    out = {}
    for scenario in fdi.SCENARIOS:
        best = np.inf
        for _ in range(repeat):
            s = build_run(cfg, scenario, robot=robot, engine=engine, record=True)
            execute(s)
            best = min(best, s.wall)
        out[scenario] = best
    return out


def floor(cfg: fdi.Config, repeat: int) -> tuple[float, np.ndarray]:
    o, c, dt = cfg.observer, cfg.controller, cfg.simulation.dt
    flt = fdi.ImpedanceFilter(c.Md, c.Bd, c.Kd, dt)
    fc = np.stack([cfg.plant.coulomb_positive, cfg.plant.coulomb_negative], axis=1)
    args = (
        cfg.simulation.steps,
        dt,
        np.array(cfg.simulation.q0),
        np.array(o.Lambda),
        np.diag(o.Gamma).copy(),
        np.array(o.uncertainty.torque_bound),
        float(o.uncertainty.force_rate[0]),
        float(o.detection.margin),
        flt.Ad,
        flt.Bz,
        flt.A_acc,
        float(flt.Md_inv[0, 0]),
        float(c.Kp[0, 0]),
        float(c.Kv[0, 0]),
        fc,
        cfg.fault.onset,
        np.array(cfg.fault.value),
    )
    run_floor(*args)  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        w, _ = run_floor(*args)
        best = min(best, time.perf_counter() - t0)
    return best, w


def batch(cfg: fdi.Config, runs: int, seed: int = 0) -> tuple[float, float, list]:
    """(build [s], run [s], summaries) of a batch of ``runs`` varied runs."""
    rng = np.random.default_rng(seed)
    robot = cfg.robot.build()
    n, m = robot.nv, robot.m
    q0 = np.array(robot.difference(robot.neutral(), cfg.simulation.q0))
    t0 = time.perf_counter()
    configs = [
        vary(
            cfg,
            q0=q0 + rng.uniform(-0.1, 0.1, n),
            fault_value=cfg.fault.value * rng.uniform(0.5, 1.5, m),
            seed=i,
            robot=robot,
        )
        for i in range(runs)
    ]
    scenarios = [fdi.SCENARIOS[i % 3] for i in range(runs)]
    built = time.perf_counter() - t0
    results = simulate_batch(configs, scenarios, robots={cfg.robot: robot})
    total = time.perf_counter() - t0
    return built, total, [r.summary for r in results]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda"])
    args = ap.parse_args()
    print("## Single runs (10 s each, best of", args.repeat, "for the compiled engine)\n")
    print(
        "| arm | scenario | compiled: real time x | us/step | reference: real time x "
        "| us/step | speed-up |"
    )
    print("|---|---|---|---|---|---|---|")
    per_step = {}
    for arm in args.arms:
        cfg = fdi.load_config(ROOT / "configs" / f"{arm}.yaml")
        robot = cfg.robot.build()
        steps, horizon = cfg.simulation.steps, cfg.simulation.horizon
        fast = single(cfg, robot, "compiled", args.repeat)
        slow = single(cfg, robot, "reference", 1)
        per_step[arm] = min(fast.values()) / steps
        for sc in fdi.SCENARIOS:
            print(
                f"| {arm} | {sc} | {horizon / fast[sc]:.1f} | {1e6 * fast[sc] / steps:.1f} "
                f"| {horizon / slow[sc]:.1f} | {1e6 * slow[sc] / steps:.0f} "
                f"| {slow[sc] / fast[sc]:.1f} |",
                flush=True,
            )
    if "reyes_kelly" in args.arms:
        cfg = fdi.load_config(ROOT / "configs" / "reyes_kelly.yaml")
        wall, w = floor(cfg, args.repeat)
        steps = cfg.simulation.steps
        print(
            "\n## The floor\n\nThe paper's loop in closed form, compiled: "
            f"{1e6 * wall / steps:.2f} us/step ({cfg.simulation.horizon / wall:.0f}x real time; "
            f"w at 10 s {np.round(w, 2).tolist()} N). The generic engine's accommodated run: "
            f"{1e6 * per_step['reyes_kelly']:.2f} us/step, "
            f"{per_step['reyes_kelly'] * steps / wall:.1f} times the floor."
        )
    print(f"\n## Batches of {args.runs} ten-second runs (posture, fault, seed and scenario vary)\n")
    print(
        "| arm | varied configs [s] | total, building the runs included [s] | runs/s "
        "| detected (faulty runs) | false alarms |"
    )
    print("|---|---|---|---|---|---|")
    for arm in args.arms:
        cfg = fdi.load_config(ROOT / "configs" / f"{arm}.yaml")
        built, total, summaries = batch(cfg, args.runs)
        faulty = [s for s in summaries if s.fault_kind is not None]
        print(
            f"| {arm} | {built:.1f} | {total:.1f} | {args.runs / total:.1f} "
            f"| {sum(s.detected for s in faulty)}/{len(faulty)} "
            f"| {sum(s.false_alarms > 0 for s in summaries)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
