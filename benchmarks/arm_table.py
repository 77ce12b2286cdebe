"""Run every shipped config, ideal and with its uncertainty, and print the table of
docs/arms.md (and the numbers the issues ask for).

    python benchmarks/arm_table.py [configs/panda.yaml ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import fdi

ROOT = Path(__file__).resolve().parents[1]


def within_limits(robot: fdi.Robot, q: np.ndarray) -> bool:
    """Every bounded one-coordinate joint stays within its URDF limits along the run."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for joint in robot.model.joints[1:]:
        if joint.nq == 1 and np.isfinite(lo[joint.idx_q]) and hi[joint.idx_q] > lo[joint.idx_q]:
            col = q[:, joint.idx_q]
            if col.min() < lo[joint.idx_q] - 1e-9 or col.max() > hi[joint.idx_q] + 1e-9:
                return False
    return True


def row(path: Path, ideal: bool) -> str:
    cfg = fdi.load_config(path)
    robot = cfg.robot.build()
    runs = {sc: fdi.simulate(cfg, sc, ideal=ideal, robot=robot) for sc in fdi.SCENARIOS}
    h, f, a = (runs[s].summary for s in fdi.SCENARIOS)
    inside = within_limits(robot, runs["accommodated"].series["q"])
    ratio = f.impedance_error_rms_after_fault / max(a.impedance_error_rms_after_fault, 1e-12)
    settle = a.identification_settling_time
    delay = a.detection_delay
    return (
        f"| {path.stem} | {'ideal' if ideal else 'uncertain'} | {robot.nv} | {robot.m} "
        f"| {h.false_alarms} | {'-' if delay is None else f'{1e3 * delay:.0f}'} "
        f"| {','.join(a.isolated_axes) or '-'} "
        f"| {'-' if settle is None else f'{settle - cfg.fault.onset:.2f}'} "
        f"| {a.identification_error_final:.2f} "
        f"| {1e3 * f.impedance_error_rms_after_fault:.2f} "
        f"| {1e3 * a.impedance_error_rms_after_fault:.2f} | {ratio:.1f} "
        f"| {h.max_estimate_norm_before_fault:.2f} | {inside} |"
    )


def main() -> None:
    paths = [Path(p) for p in sys.argv[1:]] or sorted((ROOT / "configs").glob("*.yaml"))
    print(
        "| config | plant | n | m | false alarms (healthy) | detection delay [ms] "
        "| isolated | w within 2 % after onset [s] | id. error [N] | xi rms fault [mm] "
        "| xi rms accommodated [mm] | reduction | max ‖w‖ before fault [N] "
        "| inside joint limits |"
    )
    print("|" + "---|" * 14)
    for p in paths:
        for ideal in (True, False):
            print(row(p, ideal), flush=True)


if __name__ == "__main__":
    main()
