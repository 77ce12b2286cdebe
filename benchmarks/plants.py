"""Every shipped config on fdi's own plant and on MuJoCo, side by side (docs/model.md,
"MuJoCo"): the detection time, the diagnosis and the final estimate of the fault and
accommodated scenarios, and the real-time factor of each, in one run on this machine.

By default MuJoCo's Coulomb friction is its own friction-loss constraint, another law than
fdi's tanh. ``--coulomb-law tanh`` gives MuJoCo fdi's law (``plant.coulomb.law: tanh``), so
that both plants feel the same friction; ``--frictionless`` drops the Coulomb friction from
both. What then remains is the integration, the sensor and the joint limits. Needs the
``mujoco`` extra.

    python benchmarks/plants.py [--frictionless | --coulomb-law tanh] [--horizon 10]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import fdi

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frictionless", action="store_true")
    ap.add_argument("--coulomb-law", choices=("frictionloss", "tanh"), default="frictionloss")
    ap.add_argument("--horizon", type=float, default=None, help="[s] (default: the config's)")
    args = ap.parse_args()
    extra = []
    if args.horizon is not None:
        extra.append(f"simulation.horizon={args.horizon}")
    print(
        "| config | scenario | detection fdi / MuJoCo [s] | Δ [ms] | diagnosis fdi / MuJoCo "
        "| ‖w_fdi − w_MuJoCo‖ [N] | ‖w − b‖ fdi / MuJoCo [N] | limits reached (MuJoCo) "
        "| RTF fdi / MuJoCo |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for path in sorted(CONFIGS.glob("*.yaml")):
        base = fdi.load_config(path, extra)
        over = list(extra)
        if args.frictionless:
            zero = "[" + ", ".join(["0.0"] * base.n) + "]"
            over += [f"plant.coulomb.positive={zero}", f"plant.coulomb.negative={zero}"]
        cfgs = [
            fdi.load_config(path, [*over, "plant.engine=pinocchio"]),
            fdi.load_config(
                path, [*over, "plant.engine=mujoco", f"plant.coulomb.law={args.coulomb_law}"]
            ),
        ]
        b = np.asarray(base.fault.value, dtype=float) if base.fault.kind == "bias" else None
        for scenario in ("fault", "accommodated"):
            a, m = (fdi.simulate(c, scenario) for c in cfgs)
            ta, tm = a.summary.detection_time, m.summary.detection_time
            delta = "-" if ta is None or tm is None else f"{1e3 * (tm - ta):+.0f}"
            wa, wm = a.series["w"][-1], m.series["w"][-1]
            err = (
                "-" if b is None else f"{np.linalg.norm(wa - b):.2f} / {np.linalg.norm(wm - b):.2f}"
            )
            print(
                f"| {path.stem} | {scenario} | {ta} / {tm} | {delta} | "
                f"{a.summary.diagnosis} / {m.summary.diagnosis} | "
                f"{np.linalg.norm(wa - wm):.2f} | {err} | "
                f"{m.summary.joint_limit_violations} | "
                f"{a.summary.realtime_factor:.0f} / {m.summary.realtime_factor:.0f} |"
            )


if __name__ == "__main__":
    main()
