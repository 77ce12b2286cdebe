"""The acceptance table of fdi-init: for each arm, the generated config simulated as it is
(no hand edits): detection delay, false alarms, accommodation's benefit, joint limits,
and the null-space stiffness that fdi.control.null_space.design_null_space chose.
Run from benchmarks/ (the 3-DOF planar arm is written here by hand):

    python init_table.py [--out DIR] [--all]

--all: instead, every arm example-robot-data has by name (``fdi-robots``), at its table's
tip, with the error of any that fdi-init refuses.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import fdi
from fdi.config.generate import generate
from fdi.model.robot_data import ARMS, robot_data_dir

PLANAR3 = """<?xml version="1.0"?>
<robot name="planar3">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="80" velocity="3"/><dynamics damping="0.5"/></joint>
  <link name="l1"><inertial><origin xyz="0 0 0.2"/><mass value="3.0"/>
    <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.005"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="3"/><dynamics damping="0.3"/></joint>
  <link name="l2"><inertial><origin xyz="0 0 0.15"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.003"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="3"/><dynamics damping="0.2"/></joint>
  <link name="l3"><inertial><origin xyz="0 0 0.08"/><mass value="1.0"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.001"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0 0 0.15"/></joint>
  <link name="tip"/>
</robot>
"""


def arms(folder: Path) -> dict[str, tuple[str, str, str | None]]:
    erd = robot_data_dir()
    (folder / "planar3.urdf").write_text(PLANAR3)
    return {
        "planar3 (by hand)": (str(folder / "planar3.urdf"), "tip", None),
        "talos left arm": (
            str(erd / "talos_data/robots/talos_full_v2.urdf"),
            "gripper_left_base_link",
            "torso_2_link",
        ),
        # by name: the table's chain from left_arm_mount, from torso_lift_link
        "baxter_left": ("baxter_left", "left_gripper", None),
        "tiago": ("tiago", "arm_tool_link", None),
        "so101": ("so101", "gripper_frame_link", None),
        "xarm7": ("xarm7", "link_eef", None),
        "panda": ("panda", "panda_hand_tcp", None),
        "ur5": ("ur5", "tool0", None),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the generated configs here")
    ap.add_argument("--all", action="store_true", help="every arm by name")
    args = ap.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="fdi-init-"))
    folder.mkdir(parents=True, exist_ok=True)
    head = (
        f"{'arm':<18} {'n':>2} {'task':<4} {'subst':>5} {'fault [N]':>22} {'delay':>6} {'FA':>3} "
        f"{'benefit':>8} {'limits h/f/a':>13} {'null k':>7}  warnings"
    )
    print(head)
    chosen = {n: (n, e.ee_frame, None) for n, e in ARMS.items()} if args.all else arms(folder)
    for name, (source, tip, base) in chosen.items():
        try:
            r = generate(source, tip, base)
        except fdi.FdiError as exc:
            print(f"{name:<18} refused: {exc}")
            continue
        path = folder / f"{name.split()[0]}.yaml"
        path.write_text(r.text)
        cfg = fdi.load_config(path)
        res = {s: fdi.simulate(cfg, s) for s in fdi.SCENARIOS}
        f, a = res["fault"].summary, res["accommodated"].summary
        delay = "-" if f.detection_delay is None else f"{1e3 * f.detection_delay:.0f}ms"
        fa = sum(x.summary.false_alarms for x in res.values())
        benefit = f.impedance_error_rms_after_fault / a.impedance_error_rms_after_fault
        limits = "/".join(str(res[s].summary.joint_limit_violations) for s in fdi.SCENARIOS)
        from fdi.sim.checks import run_warnings

        warns = run_warnings(cfg, cfg.robot.build(), res)
        print(
            f"{name:<18} {r.robot.nv:>2} {r.robot.task:<4} {r.substeps:>5} "
            f"{r.fault.tolist()!s:>22} {delay:>6} {fa:>3} {benefit:>7.1f}x {limits:>13} "
            f"{'-' if r.null_space is None else f'{r.null_space.stiffness:.0f}':>7}  {len(warns)}"
        )
    print(f"configs in {folder}")


if __name__ == "__main__":
    main()
