"""The minimum detectable bias of each shipped config, per direction, at its own posture.

    python benchmarks/detectability.py [configs ...]

For each config, the smallest bias along each direction that is detected within 200 ms of
the onset (``fdi.minimum_detectable_bias``, bisection to 2 %), in the config's own fault
run: its posture, its person's force and its uncertainty. Directions: the task axes both
ways, the shipped fault both ways, and on a 2-D task the fault's perpendicular both ways.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import fdi

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["reyes_kelly", "panda", "ur5", "kinova", "z1"]


def directions(fault: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Labels and directions (k, m) for a task of fault.size axes."""
    m = fault.size
    labels, rows = [], []
    for i, axis in enumerate("xyz"[:m]):
        for sign, name in ((1.0, "+"), (-1.0, "-")):
            labels.append(f"{name}{axis}")
            rows.append(sign * np.eye(m)[i])
    labels += ["+fault", "-fault"]
    rows += [fault, -fault]
    if m == 2:
        perp = np.array([fault[1], -fault[0]])
        labels += ["+perp", "-perp"]
        rows += [perp, -perp]
    return labels, np.array(rows)


def main(argv: list[str] | None = None) -> None:
    names = (sys.argv[1:] if argv is None else argv) or DEFAULT
    for name in names:
        cfg = fdi.load_config(ROOT / "configs" / f"{name}.yaml")
        fault = np.asarray(cfg.fault.value, dtype=float)
        labels, rows = directions(fault)
        sizes = fdi.minimum_detectable_bias(cfg, rows)
        cells = " | ".join(f"{label} {size:.1f}" for label, size in zip(labels, sizes, strict=True))
        print(f"| {name} | {cells} | shipped fault {np.linalg.norm(fault):.1f} N |", flush=True)


if __name__ == "__main__":
    main()
