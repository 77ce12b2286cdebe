"""What fdi's changes to numba's code generation buy (docs/engine.md, "Why the kernels look
the way they do"): the first compile and the step of each arm's fault run, compiled with
numba's own (every linked kernel ``linkonce_odr``, every kernel called from kernels with
a Python entry, its module optimised and made into machine code on its own, its typing
and lowering numba's) and with fdi's (``fdi.core.codegen``: linked kernels internal, the
inner twins of kernels called from kernels left to their callers, loops neither
vectorised nor unrolled, each function's own passes at -O1; ``fdi.core.call_types``;
``fdi.core.record_values``; ``fdi.core.array_access``; a kernel called with constants
compiled once for their plain types), each in a fresh cache folder and a process of its
own, one after the other here.

    python benchmarks/linkage.py [--arms reyes_kelly panda] [--repeat 6]

The step is the best of --repeat ten-second runs (recording included), over its samples.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def measure(linkage: str, arms: list[str], repeat: int) -> dict[str, dict[str, object]]:
    """In this process: compile each arm's fault run, then time it."""
    os.environ["FDI_CACHE_DIR"] = tempfile.mkdtemp(prefix=f"fdi-linkage-{linkage}-")
    from numba.core.registry import CPUDispatcher

    import fdi.core.array_access as array_access
    import fdi.core.call_types as call_types
    import fdi.core.codegen as codegen
    import fdi.core.jit as jit
    import fdi.core.record_values as record_values

    if linkage == "numba":  # numba's own code generation and typing, without fdi's changes
        codegen.uninstall()
        call_types.uninstall()
        record_values.uninstall()
        array_access.uninstall()
        jit._Kernel._numba_type_ = CPUDispatcher._numba_type_  # no inner twins
        jit._Kernel.get_call_template = CPUDispatcher.get_call_template  # one per constant
    import fdi
    from fdi.sim.scenarios import execute
    from fdi.sim.setup import build_run

    out: dict[str, dict[str, object]] = {}
    for arm in arms:
        cfg = fdi.load_config(CONFIGS / f"{arm}.yaml")
        start = time.process_time()
        execute(build_run(cfg, "fault", record=True))
        compile_cpu = time.process_time() - start
        best = float("inf")
        for _ in range(repeat):
            s = build_run(cfg, "fault", record=True)
            execute(s)
            best = min(best, s.wall)
        r = fdi.simulate(cfg, "fault")
        out[arm] = {
            "compile_cpu": compile_cpu,
            "step_us": best / cfg.simulation.steps * 1e6,
            "w_final": [float(x) for x in r.series["w"][-1]],
            "detection": r.summary.detection_time,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=["reyes_kelly", "panda"])
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--linkage", choices=["numba", "fdi"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.linkage:  # the child process
        print(json.dumps(measure(args.linkage, args.arms, args.repeat)))
        return
    results = {}
    for linkage in ("numba", "fdi"):
        cmd = [sys.executable, __file__, "--linkage", linkage, "--repeat", str(args.repeat)]
        done = subprocess.run([*cmd, "--arms", *args.arms], capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(done.stderr)
        results[linkage] = json.loads(done.stdout.strip().splitlines()[-1])
    print("| arm | first compile, CPU [s] numba / fdi | step [us] numba / fdi | same result |")
    print("|---|---|---|---|")
    for arm in args.arms:
        a, b = results["numba"][arm], results["fdi"][arm]
        same = a["w_final"] == b["w_final"] and a["detection"] == b["detection"]
        print(
            f"| {arm} | {a['compile_cpu']:.1f} / {b['compile_cpu']:.1f} "
            f"| {a['step_us']:.2f} / {b['step_us']:.2f} | {'yes' if same else 'no'} |"
        )


if __name__ == "__main__":
    main()
