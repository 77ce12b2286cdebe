"""``fdi-robots``: the arms fdi loads by name and the robots it refuses, or one arm's
joints, limits, frames, stiffest joint, working posture and URDF problems (the report is
``fdi.cli.catalog``). Exit codes: 0, or 2 and one line for an unknown arm or bad
arguments."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .._version import __version__
from ..core.errors import ModelError
from .console import Parser, console, log

__all__ = ["main"]


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def main(argv: Sequence[str] | None = None) -> int:
    """``fdi-robots``: list the loadable arms, or inspect one (name or URDF path)."""
    console()
    p = Parser(
        prog="fdi-robots",
        description="Without an argument, list the example-robot-data arms fdi loads by "
        "name, and the robots it does not with the reason. With one (a name or a URDF "
        "path), show nq, nv, joints and limits, body frames, a suggested end-effector "
        "frame, and the problems found in the URDF.",
    )
    p.add_argument("arm", nargs="?", help="example-robot-data name or URDF path")
    p.add_argument(
        "--coulomb",
        type=float,
        default=0.01,
        metavar="FRACTION",
        help="the Coulomb friction the stiff-joint check declares, as a fraction of each "
        "joint's effort limit (default 0.01, as the shipped configs declare)",
    )
    p.add_argument("--tip", metavar="FRAME", help="the end-effector frame: adds a working posture")
    p.add_argument(
        "--base",
        metavar="FRAME",
        help="on a whole robot, the frame the arm starts from: only the chain of joints "
        "from it to --tip moves, the others are locked (config key robot.base)",
    )
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    from .catalog import arm_report, list_arms, refused_robots  # the heavy layers, once it runs

    if args.arm is None:
        print(f"{'name':<28} {'ee frame':<24} {'base':<18} {'locked joints':<42} urdf")
        for name, e in list_arms().items():
            print(
                f"{name:<28} {e.ee_frame:<24} {e.base or '-':<18} "
                f"{', '.join(e.locked_joints) or '-':<42} {e.urdf}"
            )
        print("\nnot loaded by name (a URDF path still loads any of them):")
        for name, why in refused_robots().items():
            print(f"  {name}: {why.reason}")
        return 0
    try:
        if args.base and not args.tip:
            raise ModelError("--base: needs --tip, the frame the chain runs to")
        rep = arm_report(args.arm, coulomb=args.coulomb, tip=args.tip, base=args.base)
    except ModelError as exc:
        log.error("fdi-robots: error: %s", exc)
        return 2
    print(f"{rep.name}: {rep.urdf}")
    print(f"nq = {rep.nq}, nv = {rep.nv} (locked: {', '.join(rep.locked_joints) or 'none'})")
    print(f"suggested ee_frame: {rep.suggested_ee_frame}")
    kept = [j for j in rep.joints if j.index is not None]  # in the joint vector's order
    reordered = [j.urdf_index for j in kept] != sorted(j.urdf_index for j in kept)
    print(
        "\njoints in the order of the joint vector (per-joint config values follow it)"
        + ("; the URDF lists them in another order (its column 'urdf #')" if reordered else "")
    )
    print(
        f"{'v':>3} {'joint':<28} {'type':<11} {'lower':>9} {'upper':>9} {'effort':>8} "
        f"{'velocity':>9} {'damping':>8}" + (f" {'urdf #':>6}" if reordered else "")
    )
    for j in rep.joints:
        print(
            f"{'-' if j.index is None else j.index:>3} {j.name:<28} {j.type:<11} "
            f"{_fmt(j.lower):>9} {_fmt(j.upper):>9} {_fmt(j.effort):>8} {_fmt(j.velocity):>9} "
            f"{_fmt(j.damping):>8}" + (f" {j.urdf_index:>6}" if reordered else "")
        )
    if rep.stiffness is not None:
        s = rep.stiffness
        print(
            f"\nstiffest joint at the neutral posture (URDF damping, Coulomb friction "
            f"{100 * rep.coulomb:g} % of each effort limit over 0.01 rad/s): {s.joint}, "
            f"{s.rate:.0f} 1/s: {s.substeps} RK4 substeps per 1 ms period"
            + ("" if s.substeps == 1 else " (plant.substeps: auto picks them)")
        )
    if args.base:
        print(
            f"\nchain from {args.base} to {args.tip}: {len(rep.chain)} joints "
            f"({', '.join(rep.chain)}); {len(rep.locked_joints)} others locked"
        )
    if rep.posture is not None:
        pose = rep.posture
        print(
            f"\nworking posture (initial.q), the best sigma_min(J) of {pose.candidates} "
            "postures 10 % inside the limits, holding the arm up within half of each effort "
            f"limit: [{', '.join(f'{a:.3f}' for a in pose.angles)}] rad, sigma_min "
            f"{pose.sigma_min:.3f} m"
        )
        axes = "xyz"[: len(rep.force_equivalent)]
        print(
            "force equivalent there of the declared Coulomb friction, along "
            + ", ".join(f"{a} {f:.3g} N" for a, f in zip(axes, rep.force_equivalent, strict=True))
            + ": a bias smaller than this along an axis hides in the declared uncertainty"
        )
    print("\nbody frames: " + ", ".join(rep.body_frames))
    print("\nproblems: " + ("none" if not rep.problems else ""))
    for problem in rep.problems:
        print(f"  - {problem}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
