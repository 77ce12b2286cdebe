"""RK4 against semi-implicit Euler (``plant.integrator``) on every shipped config, side by
side in one run on this machine (docs/model.md, "The integrator"): the substeps each needs
(``auto``: from the stiffest joint at the initial posture, against each method's
stability bound), the detection, the diagnosis, the final estimates and the real-time
factor of the fault and accommodated scenarios.

    python benchmarks/integrators.py [--horizon 10] [--plant pinocchio]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import fdi
from fdi.sim.setup import build_run

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=None, help="[s] (default: the config's)")
    ap.add_argument("--plant", choices=("pinocchio", "mujoco"), default="pinocchio")
    args = ap.parse_args()
    extra = [f"plant.engine={args.plant}", "plant.substeps=auto"]
    if args.horizon is not None:
        extra.append(f"simulation.horizon={args.horizon}")
    print(
        "| config | scenario | substeps RK4 / SI | detection RK4 / SI [s] | diagnosis RK4 / SI "
        "| ‖w_RK4 − w_SI‖ [N] | ‖w − b‖ RK4 / SI [N] | RTF RK4 / SI |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for path in sorted(CONFIGS.glob("*.yaml")):
        cfgs = [
            fdi.load_config(path, [*extra, f"plant.integrator={i}"])
            for i in ("rk4", "semi_implicit")
        ]
        sub = [build_run(c, "fault").run.plant.substeps for c in cfgs]
        b = np.asarray(cfgs[0].fault.value, dtype=float)
        for scenario in ("fault", "accommodated"):
            a, s = (fdi.simulate(c, scenario) for c in cfgs)
            wa, ws = a.series["w"][-1], s.series["w"][-1]
            print(
                f"| {path.stem} | {scenario} | {sub[0]} / {sub[1]} | "
                f"{a.summary.detection_time} / {s.summary.detection_time} | "
                f"{a.summary.diagnosis} / {s.summary.diagnosis} | {np.linalg.norm(wa - ws):.3f} | "
                f"{np.linalg.norm(wa - b):.2f} / {np.linalg.norm(ws - b):.2f} | "
                f"{a.summary.realtime_factor:.0f} / {s.summary.realtime_factor:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
