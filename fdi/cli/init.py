"""``fdi-init SOURCE --tip FRAME [--base FRAME] [--out arm.yaml]``: a commented experiment
config for an arm (``fdi.config.generate``). Exit codes: 0 written, 2 bad arguments or arm."""

from __future__ import annotations

import argparse
import os
import stat
import sys
from collections.abc import Sequence
from pathlib import Path

from .._version import __version__
from ..core.errors import FdiError
from .console import Parser, console, guarded

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    console()
    p = Parser(
        prog="fdi-init",
        description="Write a complete, commented experiment config for an arm: the chain "
        "from --base to --tip, a working posture, the declared model, the substeps, the "
        "gains and a fault sized from the declared uncertainty (docs/arms.md).",
    )
    p.add_argument("source", help="URDF path or example-robot-data name")
    p.add_argument("--tip", required=True, metavar="FRAME", help="the end-effector frame")
    p.add_argument("--base", metavar="FRAME", help="on a whole robot, where the arm starts")
    p.add_argument("--task", help="task axes (default: those the tip moves along)")
    p.add_argument("--out", metavar="FILE", help="the config to write (default <arm>.yaml)")
    p.add_argument("--force", action="store_true", help="replace --out if it is a file already")
    p.add_argument("--seed", type=int, default=0, help="seed of the posture search")
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    # every failure here is the arm or the arguments given: bad input, exit 2
    return guarded("fdi-init", lambda: _init(args), bad_input=(FdiError, OSError))


def _init(args: argparse.Namespace) -> int:
    from ..config.generate import generate, write  # the heavy layers, once it runs

    if args.out:  # refused before the minute of work, when it can be
        check_out(Path(args.out), args.source, args.force)
    result = generate(args.source, args.tip, args.base, args.task, args.seed)
    out = Path(args.out or f"{result.robot.name}.yaml")
    check_out(out, args.source, args.force)
    write(result, out, replace=args.force)
    for w in result.warnings:
        print(f"fdi-init: warning: {w}", file=sys.stderr)
    print(
        f"{out}: {result.robot.name}, n = {result.robot.nv}, task {result.robot.task}, "
        f"fault {result.fault.tolist()} N; run it with: fdi-sim --robot {out}"
    )
    return 0


def check_out(out: Path, source: str, force: bool) -> None:
    """Refuse an --out that is not a new file, or an existing regular file with --force;
    never the URDF read (even with --force), never a link, a device, a FIFO or a folder."""
    if out.is_symlink():
        raise FdiError(f"--out: {out} is a symbolic link; give the file itself")
    if not out.exists():
        return
    if out.is_dir():
        raise FdiError(f"--out: {out} is a folder, expected a config file to write")
    if not stat.S_ISREG(out.stat().st_mode):
        raise FdiError(
            f"--out: {out} is not a regular file (a device or a FIFO); fdi-init never replaces one"
        )
    src = Path(source)
    if src.exists() and os.path.samefile(src, out):
        raise FdiError(f"--out: {out} is the URDF this config is generated from")
    if not force:
        raise FdiError(f"--out: {out} exists; give another file, or --force to replace it")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
