"""``fdi-sim``: the paper's experiment from a config file. Exit codes: 0 success, 1 runtime
failure, 2 bad config or arguments, 130 interrupted (what finished is kept)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._version import __version__
from .config import load_config
from .console import Parser, console, guarded, log
from .errors import ModelError
from .logs import from_series, write_log
from .records import Config
from .results import write_csv, write_json, write_npz
from .robot import Robot
from .run_folder import RunFolder, deferred_signals
from .run_warnings import run_warnings
from .series import column_names
from .sim import ENGINES, SCENARIOS, RunResult, axis_names, simulate_all

__all__ = ["main", "robots_main"]


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="fdi-sim",
        description="Run the seed paper's experiment: healthy, faulty, then faulty and "
        "accommodated. Writes summary.json, time series (.npz, .csv) and figures.",
    )
    p.add_argument("--robot", required=True, metavar="CONFIG", help="experiment YAML file")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/<config name>)")
    p.add_argument("--scenario", choices=(*SCENARIOS, "all"), default="all")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key with a YAML value, e.g. --set observer.gamma=[1.0e4,1.0e4]",
    )
    p.add_argument(
        "--ideal",
        action="store_true",
        help="plant = nominal model, no noise; the observer declares no uncertainty",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--log",
        choices=LOG_FORMATS,
        default="csv",
        help="also write each scenario as a log that fdi-diagnose reads (docs/integrators.md): "
        "<scenario>.log.csv (the default), .csv.gz, .parquet, a ROS 2 bag (mcap or sqlite3), "
        "or none",
    )
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default="compiled",
        help="compiled (numba, the default) or reference (Pinocchio in Python)",
    )
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    return p


def _row(r: RunResult) -> str:
    s = r.summary.to_dict()

    def num(key: str, scale: float = 1.0, fmt: str = "{:.2f}") -> str:
        v = s.get(key)
        return "-" if v is None else fmt.format(v * scale)

    w = s.get("fault_estimate_final") or []
    return (
        f"{r.name:<13} {('yes' if s['detected'] else 'no'):<9} {num('detection_delay', 1e3):>10}"
        f" {s['false_alarms']:>6} {'[' + ', '.join(f'{x:.2f}' for x in w) + ']':>18}"
        f" {num('identification_error_final'):>9} {num('impedance_error_rms_after_fault', 1e3):>10}"
        f" {num('impedance_error_final', 1e3):>9} {num('realtime_factor', 1.0, '{:.1f}'):>6}"
        f"  {s['diagnosis']}" + (f" ({s['contact_link']})" if s.get("contact_link") else "")
    )


HEADER = (
    f"{'scenario':<13} {'detected':<9} {'delay[ms]':>10} {'FA':>6} {'w final [N]':>18}"
    f" {'id.err[N]':>9} {'xi rms[mm]':>10} {'xi end[mm]':>9} {'RTF':>6}  diagnosis"
)


def run(cfg: Config, args: argparse.Namespace) -> int:
    out = Path(args.out or cfg.output.dir or Path("runs") / cfg.name)
    names = SCENARIOS if args.scenario == "all" else (args.scenario,)
    with RunFolder(out) as folder:  # checked and locked before anything is simulated
        return _simulate_into(cfg, args, names, folder)


def _simulate_into(
    cfg: Config, args: argparse.Namespace, names: Sequence[str], folder: RunFolder
) -> int:
    robot = cfg.robot.build()
    summary: dict[str, Any] = {
        "config": cfg.path,
        "robot": robot.describe(),
        "fdi_version": __version__,
        "ideal": bool(args.ideal),
        "overrides": list(args.set),
        "completed": False,
        "files": [],  # exactly the files of this run, summary.json aside
        "scenarios": {},
    }
    results: dict[str, RunResult] = {}
    joints = [robot.model.names[i] for i in range(1, robot.model.njoints)]
    columns = column_names(_config_names(robot), joints, axis_names(robot))
    print(HEADER)
    try:
        for r in simulate_all(cfg, names, ideal=args.ideal, robot=robot, engine=args.engine):
            # a finished scenario is written whole: an interrupt waits until it is
            with deferred_signals():
                name = r.name
                results[name] = r
                write_npz(folder.path(f"{name}.npz"), r.series)
                write_csv(folder.path(f"{name}.csv"), r.series, columns)
                _write_log(folder.path(""), name, robot, r, args.log)
                summary["files"] = folder.files()
                summary["scenarios"][name] = r.summary.to_dict()
                write_json(folder.path("summary.json"), summary)
            print(_row(r), flush=True)
            if not r.completed:
                raise KeyboardInterrupt
        summary["warnings"] = run_warnings(cfg, robot, results)
        for line in summary["warnings"]:
            log.warning("fdi-sim: warning: %s", line)
        if cfg.output.plots and not args.no_plots:
            from .plots import save_figures  # matplotlib only when figures are wanted

            save_figures(results, folder.path(""))
        summary["completed"] = True
        summary["files"] = folder.files()
        write_json(folder.path("summary.json"), summary)
    except KeyboardInterrupt:
        if summary["scenarios"]:
            with deferred_signals():  # the manifest says what is there: figures done too
                summary["files"] = folder.files()
                write_json(folder.path("summary.json"), summary)
            folder.publish()
            done = ", ".join(summary["scenarios"])
            log.warning(
                "fdi-sim: interrupted; kept the finished scenarios (%s) in %s", done, folder.out
            )
        else:
            log.warning(
                "fdi-sim: interrupted before a scenario finished; %s is unchanged", folder.out
            )
        raise
    folder.publish()
    print(f"results in {folder.out}")
    return 0


LOG_FORMATS = ("csv", "csv.gz", "parquet", "mcap", "sqlite3", "none")


def _write_log(out: Path, name: str, robot: Robot, r: RunResult, fmt: str) -> None:
    """The scenario as a robot would log it; replayed by fdi-diagnose it gives the same
    estimate and alarms."""
    if fmt == "none":
        return
    data = from_series(robot, r.series, name)
    if fmt in ("mcap", "sqlite3"):
        from .rosbag import write_bag  # rosbags only for bags

        write_bag(out / f"{name}.bag", robot, data, storage=fmt)
    else:
        write_log(out / f"{name}.log.{fmt}", robot, data)


def _config_names(robot: Robot) -> list[str]:
    """A name per configuration coordinate: the joint's, with _cos/_sin for continuous ones."""
    out = []
    for i in range(1, robot.model.njoints):
        j, name = robot.model.joints[i], robot.model.names[i]
        out.extend([name] if j.nq == 1 else [f"{name}_cos", f"{name}_sin"][: j.nq])
    return out


def main(argv: Sequence[str] | None = None) -> int:
    console()
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return guarded("fdi-sim", lambda: run(load_config(args.robot, args.set), args))


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def robots_main(argv: Sequence[str] | None = None) -> int:
    """``fdi-robots``: list the loadable arms, or inspect one (name or URDF path)."""
    from .catalog import arm_report, list_arms, refused_robots  # yourdfpy only here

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
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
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
        p = rep.posture
        print(
            f"\nworking posture (initial.q), the best sigma_min(J) of {p.candidates} postures "
            f"10 % inside the limits, holding the arm up within half of each effort limit: "
            f"[{', '.join(f'{a:.3f}' for a in p.angles)}] rad, sigma_min {p.sigma_min:.3f} m"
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
