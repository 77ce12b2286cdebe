"""``fdi-sim``: the paper's experiment from a config file. Exit codes: 0 success, 1 runtime
failure, 2 bad config or arguments, 130 interrupted (what finished is kept)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..core.series import column_names
from ..core.signals import deferred_signals
from ..io.atomic import write_csv, write_json, write_npz
from ..io.run_folder import RunFolder
from ..sim.names import ENGINES, SCENARIOS
from ..world.names import PLANT_ENGINES

if TYPE_CHECKING:  # the heavy layers load when a run starts, not for --help
    from ..model.robot import Robot
    from ..sim.experiment import Config
    from ..sim.run import RunResult
from .console import Parser, console, guarded, log

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="fdi-sim",
        description="Run the seed paper's experiment: healthy, faulty, then faulty and "
        "accommodated. Writes summary.json, time series (.npz, .csv) and figures.",
    )
    p.add_argument(
        "--robot",
        required=True,
        metavar="CONFIG",
        help="experiment YAML file, or a shipped config's name (reyes_kelly, reyes_kelly_ideal, "
        "panda, ur5, kinova, z1)",
    )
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
        "--csv",
        action="store_true",
        help="also write every series as <scenario>.csv (the .npz holds them all already)",
    )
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
    p.add_argument(
        "--plant",
        choices=PLANT_ENGINES,
        help="who integrates the true arm, overriding the config's plant.engine: pinocchio "
        "(fdi's own plant) or mujoco (MuJoCo, with its wrist F/T sensor; the mujoco extra)",
    )
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    return p


def _w_width(m: int) -> int:
    """The width of the "w final" column: m numbers of up to 7 characters ("-100.00"),
    comma-separated in brackets, never narrower than its title."""
    return max(len("w final [N]"), 9 * m)


def _row(r: RunResult, m: int) -> str:
    s = r.summary.to_dict()

    def num(key: str, scale: float = 1.0, fmt: str = "{:.2f}") -> str:
        v = s.get(key)
        return "-" if v is None else fmt.format(v * scale)

    w = s.get("fault_estimate_final") or []
    return (
        f"{r.name:<13} {('yes' if s['detected'] else 'no'):<9} {num('detection_delay', 1e3):>10}"
        f" {s['false_alarms']:>6} {'[' + ', '.join(f'{x:.2f}' for x in w) + ']':>{_w_width(m)}}"
        f" {num('identification_error_final'):>9} {num('impedance_error_rms_after_fault', 1e3):>10}"
        f" {num('impedance_error_final', 1e3):>10} {num('realtime_factor', 1.0, '{:.1f}'):>6}"
        f"  {_diagnosis(s)}"
    )


def _diagnosis(s: dict[str, Any]) -> str:
    """The first diagnosis held, its link, and the final one when it changed since."""
    text = s["diagnosis"] + (f" ({s['contact_link']})" if s.get("contact_link") else "")
    if s.get("diagnosis_final", s["diagnosis"]) != s["diagnosis"]:
        text += f", finally {s['diagnosis_final']}"
    return text


def header(m: int) -> str:
    """The table's title line for an arm of m task axes (its columns as ``_row`` fills)."""
    return (
        f"{'scenario':<13} {'detected':<9} {'delay[ms]':>10} {'FA':>6} "
        f"{'w final [N]':>{_w_width(m)}} {'id.err[N]':>9} {'xi rms[mm]':>10} "
        f"{'xi end[mm]':>10} {'RTF':>6}  diagnosis"
    )


def run(cfg: Config, args: argparse.Namespace) -> int:
    out = Path(args.out or cfg.output.dir or Path("runs") / cfg.name)
    names = SCENARIOS if args.scenario == "all" else (args.scenario,)
    inputs = [*([Path(cfg.path)] if cfg.path else []), *cfg.robot.files]
    with RunFolder(out, inputs=inputs) as folder:  # checked and locked before it simulates
        return _simulate_into(cfg, args, names, folder)


def _simulate_into(
    cfg: Config, args: argparse.Namespace, names: Sequence[str], folder: RunFolder
) -> int:
    from ..sim.checks import run_warnings
    from ..sim.scenarios import simulate_all

    robot = cfg.robot.build()
    summary: dict[str, Any] = {
        "config": cfg.path,
        "robot": robot.describe(),
        "fdi_version": __version__,
        "ideal": bool(args.ideal),
        "overrides": list(args.set),
        "plant_engine": cfg.plant.engine,  # who integrated the true arm (--plant or the config)
        "coulomb_law": cfg.plant.coulomb_law,  # its dry friction: tanh or MuJoCo's frictionloss
        "completed": False,
        "files": [],  # exactly the files of this run, summary.json aside
        "scenarios": {},
    }
    results: dict[str, RunResult] = {}
    joints = [robot.model.names[i] for i in range(1, robot.model.njoints)]
    columns = column_names(_config_names(robot), joints, robot.axis_names)
    print(header(robot.m))
    try:
        for r in simulate_all(cfg, names, ideal=args.ideal, robot=robot, engine=args.engine):
            # a finished scenario is written whole: an interrupt waits until it is
            with deferred_signals():
                name = r.name
                results[name] = r
                write_npz(folder.path(f"{name}.npz"), r.series)
                if args.csv:  # the same series as the .npz, as text: on request only
                    write_csv(folder.path(f"{name}.csv"), r.series, columns)
                _write_log(folder.path(""), name, robot, r, args.log)
                summary["files"] = folder.files()
                summary["scenarios"][name] = r.summary.to_dict()
                write_json(folder.path("summary.json"), summary)
            print(_row(r, robot.m), flush=True)
            if not r.completed:
                raise KeyboardInterrupt
        summary["warnings"] = run_warnings(cfg, robot, results)
        for line in summary["warnings"]:
            log.warning("fdi-sim: warning: %s", line)
        if cfg.output.plots and not args.no_plots:
            from ..figures.paper import save_figures  # matplotlib only when figures are wanted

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
    from ..logs.files import from_series, write_log

    data = from_series(robot, r.series, name)
    if fmt in ("mcap", "sqlite3"):
        from ..logs.rosbag import write_bag  # rosbags only for bags

        write_bag(out / f"{name}.bag", robot, data, storage=fmt)
    else:
        write_log(out / f"{name}.log.{fmt}", robot, data)


def _config_names(robot: Robot) -> list[str]:
    """A name per configuration coordinate: the joint's, with _cos/_sin for continuous ones."""
    out: list[str] = []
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

    def go() -> int:
        from ..config.experiment import load_config  # the heavy layers, once a run starts

        plant = [f"plant.engine={args.plant}"] if args.plant else []
        return run(load_config(args.robot, [*args.set, *plant]), args)

    return guarded("fdi-sim", go)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
