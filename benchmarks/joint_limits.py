"""The fault estimate when a joint reaches its limit, on fdi's plant and on MuJoCo
(docs/model.md, "Joint limits").

The Panda (configs/panda.yaml) starts with joint 4 near its lower limit (-3.0718 rad) and
no null-space stiffness, so that the biased reading, unaccommodated, swings the arm onto
the stop. Each run is made with the observer's hold at the limits on and off
(``observer.joint_limits.enabled``); printed: when a joint first reached a limit, the
samples on a stop, the samples the observer held, and the identification error |w - b|
[N] just before the first stop and at the end. fdi's plant runs with and without its
Coulomb friction (the friction alone costs the estimate several newtons on this swing);
MuJoCo with its ``frictionloss`` and soft joint limits (needs ``pip install mujoco``).

    python joint_limits.py [--horizon 4.0] [--q4 -3.0 -2.7]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import fdi

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def overrides(q4: float, onset: float, horizon: float, hold: bool) -> list[str]:
    return [
        f"simulation.horizon={horizon}",
        f"fault.onset={onset}",
        "controller.null_space={stiffness: 0.0, damping: 10.0}",
        f"initial.q=[0.0, -0.785, 0.0, {q4}, 0.0, 1.571, 0.785]",
        f"observer.joint_limits.enabled={str(hold).lower()}",
    ]


def fdi_plant(q4: float, horizon: float, hold: bool, friction: bool) -> dict:
    extra = [] if friction else ["plant.coulomb={positive: 0.0}"]
    cfg = fdi.load_config(CONFIGS / "panda.yaml", [*overrides(q4, 1.0, horizon, hold), *extra])
    lo, hi = cfg.robot.build().limits
    s = fdi.simulate(cfg, "fault").series
    stop = np.any((s["q"] < lo) | (s["q"] > hi), axis=1)
    err = np.linalg.norm(s["w"] - s["fault_true"], axis=1)
    first = int(np.argmax(stop)) if stop.any() else None
    return {
        "first": None if first is None else float(s["t"][first]),
        "at_stop": int(stop.sum()),
        "held": int(np.sum(s["at_limit"])),
        "before": None if first is None else float(err[first - 1]),
        "end": float(err[-1]),
    }


def mujoco_plant(q4: float, horizon: float, hold: bool) -> dict:
    sys.path.insert(0, str(Path(__file__).parent))
    import mujoco_check

    extra = tuple(overrides(q4, mujoco_check.ONSET, horizon, hold))
    over = {"bias": True, "limits": True, "raw": True, "horizon": horizon - mujoco_check.ONSET}
    r = mujoco_check.run("panda", "limit", over, extra)
    return {
        "first": None,
        "at_stop": r["at_stop"],
        "held": r["held"],
        "before": None,
        "end": r["w_error"],
    }


def fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=4.0, help="[s]")
    ap.add_argument("--q4", type=float, nargs="+", default=[-3.0, -2.7], help="[rad]")
    ap.add_argument("--no-mujoco", action="store_true")
    args = ap.parse_args()
    cols = ["plant", "q4(0) [rad]", "hold", "first stop [s]", "on a stop", "held"]
    cols += ["error before [N]", "error at the end [N]"]
    print("| " + " | ".join(cols) + " |")
    print("|---|---|---|---|---|---|---|---|")
    for q4 in args.q4:
        rows = []
        for hold in (True, False):
            rows.append(("fdi, Coulomb", hold, fdi_plant(q4, args.horizon, hold, True)))
            rows.append(("fdi, no Coulomb", hold, fdi_plant(q4, args.horizon, hold, False)))
            if not args.no_mujoco:
                rows.append(("MuJoCo", hold, mujoco_plant(q4, args.horizon, hold)))
        for plant, hold, r in sorted(rows, key=lambda x: (x[0], not x[1])):
            print(
                f"| {plant} | {q4} | {'on' if hold else 'off'} | {fmt(r['first'])} | "
                f"{r['at_stop']} | {r['held']} | {fmt(r['before'])} | {fmt(r['end'])} |"
            )


if __name__ == "__main__":
    main()
