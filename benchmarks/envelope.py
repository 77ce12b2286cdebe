"""Healthy runs over an operating envelope: does the sampled-data bound hold?

    python benchmarks/envelope.py [--runs 200] [--horizon 2.0] [--plant mujoco] [configs ...]

For each config: --runs healthy runs, each from its own posture across the workspace (2-DOF
arm: q1 in [-1, 1], |q2| in [0.4, 2.6] rad; other arms: within their limits, 0.3 rad in,
with sigma_min(J) > 0.1 m), under a person's force whose rate stays within the declared
bound L (observer.uncertainty.force_rate): sines of 2 to 10 Hz, ramps and tanh profiles at
amplitude A (the config's own amplitude) capped by L, and a spring-damper hand, with a 5 %
mass error on a third of the runs (declared to the observer). Reported: false alarms, the
largest residual/threshold before any fault, and the largest force rate seen. The worst
runs are run again at dt = 0.1 ms, near the continuous observer, for the bound's slack.
``--plant mujoco``: MuJoCo integrates the arm and its F/T sensor reads the force
(``plant.engine: mujoco``, the ``mujoco`` extra).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

import fdi
from fdi.sim.batch import simulate_batch, vary
from fdi.world.interaction import Hand, Interaction, Ramp, Sine, Tanh

ROOT = Path(__file__).resolve().parents[1]


def posture(robot: fdi.Robot, rng: np.random.Generator) -> np.ndarray:
    """Joint angles (n,) from the neutral configuration, across the workspace."""
    if robot.nv == 2:
        q2 = rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 2.6)
        return np.array([rng.uniform(-1.0, 1.0), q2])
    for _ in range(1000):
        q = robot.random_configuration(rng, margin=0.3)
        if np.linalg.svd(robot.jacobian(q), compute_uv=False).min() > 0.1:
            return robot.difference(robot.neutral(), q)
    raise RuntimeError("no posture away from singularities")


def force(cfg: fdi.Config, rng: np.random.Generator, i: int) -> fdi.Config:
    m = cfg.m
    L = 2000.0  # the envelope's forces: a person's, at most 2000 N/s
    A = float(np.max(np.abs(getattr(cfg.interaction, "amplitude", [20.0]))))
    direction = rng.uniform(-1.0, 1.0, m)
    kind = i % 4
    if kind == 0:
        f = rng.uniform(2.0, 10.0)
        a = min(A, 0.95 * L / (2 * math.pi * f))  # rate a 2 pi f <= L
        inter: Interaction = Sine(a * direction, f)
    elif kind == 1:
        inter = Ramp(A * direction, rng.uniform(0.1, 0.5), A / (0.95 * L) * rng.uniform(1, 5))
    elif kind == 2:
        inter = Tanh(A * direction, 0.95 * L / A * rng.uniform(0.2, 1.0))  # rate A r <= L
    else:
        inter = Hand(
            np.full(m, rng.uniform(200.0, 1000.0)),
            np.full(m, rng.uniform(10.0, 60.0)),
            rng.uniform(-0.03, 0.03, m),
        )
    cfg = dataclasses.replace(cfg, interaction=inter)
    if i % 3 == 0:
        scale = rng.choice([0.95, 1.05])
        unc = dataclasses.replace(cfg.observer.uncertainty, mass_error=0.05)
        cfg = dataclasses.replace(
            cfg,
            plant=dataclasses.replace(cfg.plant, mass_scale=float(scale)),
            observer=dataclasses.replace(cfg.observer, uncertainty=unc),
        )
    return cfg


def envelope(path: Path, runs: int, horizon: float, overrides=(), seed: int = 0):
    base = fdi.load_config(path, [f"simulation.horizon={horizon}", *overrides])
    robot = base.robot.build()
    rng = np.random.default_rng(seed)
    configs = []
    for i in range(runs):
        cfg = vary(base, q0=posture(robot, rng), seed=i, robot=robot)
        configs.append(force(cfg, rng, i))
    results = simulate_batch(configs, "healthy", robots={base.robot: robot})
    return configs, [r.summary for r in results]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("configs", nargs="*")
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--horizon", type=float, default=2.0)
    ap.add_argument("--set", action="append", default=[], help="override every config")
    ap.add_argument("--plant", choices=("pinocchio", "mujoco"), default="pinocchio")
    args = ap.parse_args()
    args.set.append(f"plant.engine={args.plant}")
    paths = [Path(p) for p in args.configs] or [
        ROOT / "configs" / f"{n}.yaml" for n in ("reyes_kelly", "panda", "ur5", "kinova", "z1")
    ]
    print(
        "| config | runs | false-alarm runs | worst residual/threshold | median "
        "| max force rate seen [N/s] | worst at dt = 0.1 ms |"
    )
    print("|---|---|---|---|---|---|---|")
    for path in paths:
        configs, summaries = envelope(path, args.runs, args.horizon, args.set)
        ratios = np.array([s.max_residual_over_threshold_before_fault for s in summaries])
        alarms = sum(s.false_alarms > 0 for s in summaries)
        rate = max(s.max_force_rate for s in summaries)
        worst = configs[int(np.argmax(ratios))]
        fine = dataclasses.replace(worst, simulation=dataclasses.replace(worst.simulation, dt=1e-4))
        fine_ratio = fdi.simulate(fine, "healthy", record=False).summary
        print(
            f"| {path.stem} | {len(summaries)} | {alarms} | {ratios.max():.3f} "
            f"| {np.median(ratios):.3f} | {rate:.0f} "
            f"| {fine_ratio.max_residual_over_threshold_before_fault:.3f} |",
            flush=True,
        )
        print(
            f"  worst: {worst.interaction.describe()}, "
            f"q0 {np.round(worst.simulation.q0, 2).tolist()}, mass {worst.plant.mass_scale}"
        )


if __name__ == "__main__":
    main()
