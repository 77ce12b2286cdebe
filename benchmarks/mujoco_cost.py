"""Where a period of the MuJoCo engine goes (docs/model.md, "MuJoCo as the plant"): each
call of the loop timed alone, 3000 times, on a shipped config's fault run, side by side in
one run on this machine.

    python benchmarks/mujoco_cost.py [--arm panda]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import mujoco

import fdi
from fdi.core.record_address import pack
from fdi.sim.compiled_engine import packed_entry
from fdi.sim.mujoco_engine import mujoco_plant
from fdi.sim.setup import build_run

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
CALLS = 3000


def per_call(fn: Callable[[int], object]) -> float:
    """Mean cost of fn(k) over CALLS calls [us]."""
    start = time.perf_counter()
    for k in range(CALLS):
        fn(k)
    return (time.perf_counter() - start) / CALLS * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="panda")
    args = ap.parse_args()
    cfg = fdi.load_config(CONFIGS / f"{args.arm}.yaml", ["plant.engine=mujoco"])
    setup = build_run(cfg, "fault")
    R, plant = setup.run, mujoco_plant(setup)
    run = packed_entry(pack(R))  # as the MuJoCo engine: one sample of a sensed run per call

    def one_sample(k: int) -> None:
        R.status[0] = k
        run(k + 1)

    f, tau, dt = R.state.f_true, R.state.ctrl.tau, cfg.simulation.dt
    costs = {
        "fdi's compiled sample": per_call(one_sample),
        "the sensor's read (kinematics, forces, forward, conversion)": per_call(
            lambda k: plant.sense(k * dt, f)
        ),
        "  of which mj_forward": per_call(lambda k: mujoco.mj_forward(plant.model, plant.data)),
        "the plant's period (forces, mj_step per substep, state)": per_call(
            lambda k: plant.step(k * dt, tau, dt)
        ),
        "  of which mj_step": per_call(lambda k: mujoco.mj_step(plant.model, plant.data)),
    }
    print(f"## {args.arm} on MuJoCo {mujoco.__version__}, {plant.substeps} substep(s)\n")
    print("| call | us |\n|---|---|")
    for name, us in costs.items():
        print(f"| {name} | {us:.1f} |")


if __name__ == "__main__":
    main()
