"""Where the first compile of the engine goes (docs/engine.md, "The first compile"): one
cold compile of a shipped config's fault run, in a fresh cache folder, with numba's own
timers (the compile events, the pipeline's passes and LLVM's pass timings), on this machine.

    python benchmarks/compile_cost.py [--arm reyes_kelly] [--top 12]

It prints the CPU time of the whole compile, the time in LLVM, and what each compiled
kernel cost, split into numba's typing and lowering, LLVM's optimisation of the kernel
itself and of its CPython wrapper, the re-optimisation of everything it links in, and the
machine code; then each kernel's own share of numba's Python.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


CATEGORIES = {
    "own": "the kernel's own function passes",
    "wrapper": "its CPython wrapper's (unboxing every array of its records)",
    "cfunc": "its C-callback wrapper's",
    "linked": "the module passes over it and every kernel it links in",
    "machine code": "the machine code of that module",
}


def _category(record_name: str) -> str:
    if record_name.startswith("Function passes on '_ZN7cpython"):
        return "wrapper"
    if record_name.startswith("Function passes on 'cfunc."):
        return "cfunc"
    if record_name.startswith("Function passes"):
        return "own"
    if record_name.startswith("Module passes"):
        return "linked"
    if record_name.startswith("Finalize"):
        return "machine code"
    return "other"


def _python_own(llvm: list, compiles: list) -> dict[str, float]:
    """Each kernel's own time in numba's Python [s, wall]: its compile, less the compiles
    nested in it (the kernels it calls, typed inside its own typing) and less LLVM's time
    while it was the innermost compile."""
    own: dict[str, float] = defaultdict(float)
    stack: list[list] = []  # [name, start, time of the nested compiles and of LLVM]
    llvm_start = 0.0
    for ts, ev in sorted(llvm + compiles, key=lambda e: e[0]):
        if ev.kind == "numba:llvm_lock":
            if ev.is_start:
                llvm_start = ts
            elif stack:
                stack[-1][2] += ts - llvm_start
        elif ev.is_start:
            d = ev.data["dispatcher"]
            stack.append(
                [f"{d.py_func.__module__.removeprefix('fdi.')}.{d.py_func.__qualname__}", ts, 0.0]
            )
        else:
            name, start, inner = stack.pop()
            own[name] += ts - start - inner
            if stack:
                stack[-1][2] += ts - start
    return own


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="reyes_kelly")
    ap.add_argument("--top", type=int, default=12, help="kernels to list")
    args = ap.parse_args()
    # a fresh cache, so that everything compiles; set before numba is imported
    os.environ["FDI_CACHE_DIR"] = tempfile.mkdtemp(prefix="fdi-compile-")
    os.environ["NUMBA_LLVM_PASS_TIMINGS"] = "1"
    from numba.core import event
    from numba.core.registry import CPUDispatcher

    import fdi

    cfg = fdi.load_config(CONFIGS / f"{args.arm}.yaml")
    cpu0 = time.process_time()
    with (
        event.install_recorder("numba:llvm_lock") as llvm,
        event.install_recorder("numba:compile") as compiles,
    ):
        fdi.simulate(cfg, "fault")
    cpu = time.process_time() - cpu0
    in_llvm, start = 0.0, 0.0
    for ts, ev in llvm.buffer:
        if ev.is_start:
            start = ts
        else:
            in_llvm += ts - start
    python_own = _python_own(llvm.buffer, compiles.buffer)

    rows = []
    totals: dict[str, float] = defaultdict(float)
    for d in gc.get_objects():
        if not isinstance(d, CPUDispatcher) or not d.py_func.__module__.startswith("fdi."):
            continue
        for sig in d.overloads:
            md = d.get_metadata(sig)
            split: dict[str, float] = defaultdict(float)
            for rec in md.get("llvm_pass_timings") or []:
                split[_category(rec.name)] += rec.timings.get_total_time()
            name = f"{d.py_func.__module__.removeprefix('fdi.')}.{d.py_func.__qualname__}"
            rows.append((sum(split.values()), name, dict(split), len(str(sig))))
            for k, v in split.items():
                totals[k] += v
    print(
        f"{args.arm}: the first compile took {cpu:.1f} s of CPU, {in_llvm:.1f} s of it "
        f"in LLVM, {cpu - in_llvm:.1f} s in numba's Python (typing, lowering, IR text)"
    )
    print(
        f"{len(rows)} kernels compiled. LLVM's own pass timers, summed over them [s] (the "
        "timers nest: compare them with each other, not with the total):"
    )
    for k in ("own", "wrapper", "cfunc", "linked", "machine code"):
        print(f"  {k:13s} {totals.get(k, 0.0):7.1f}  {CATEGORIES[k]}")
    print(f"the {args.top} costliest kernels in LLVM [s] (the signature's length in characters):")
    for total, name, split, siglen in sorted(rows, key=lambda r: -r[0])[: args.top]:
        parts = ", ".join(f"{k} {v:.1f}" for k, v in split.items() if v >= 0.05)
        print(f"  {total:6.1f}  {name} [{siglen}]: {parts}")
    print(
        f"the {args.top} costliest kernels in numba's Python [s, wall; its own, not what it calls]:"
    )
    for name, sec in sorted(python_own.items(), key=lambda r: -r[1])[: args.top]:
        print(f"  {sec:6.1f}  {name}")
    print(f"  {sum(python_own.values()):6.1f}  in all")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
