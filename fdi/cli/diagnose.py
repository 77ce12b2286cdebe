"""``fdi-diagnose``: a logged run of an arm through the observer. Exit codes: 0 success, 1
runtime failure, 2 bad config, log or arguments, 130 interrupted (what was done is kept)."""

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
from .console import Parser, console, guarded, log

if TYPE_CHECKING:  # the heavy layers load when a diagnosis starts, not for --help
    from ..config.diagnosis import DiagnosisSetup

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="fdi-diagnose",
        description="Diagnose a logged run (CSV, Parquet or a ROS 2 bag): the observer over "
        "every sample. Writes summary.json, the diagnosis series (.npz, .csv) and figures.",
    )
    p.add_argument("log", metavar="LOG", help="log file (.csv, .csv.gz, .parquet) or bag")
    p.add_argument("--config", required=True, metavar="CONFIG", help="robot/observer YAML file")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/diagnosis_<log name>)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key with a YAML value",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="only check the setup against the joints (sign, frame, tool, tare, torque "
        "convention, velocity units) and print it; exit 2 when a mistake is likely",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--no-mcap",
        action="store_true",
        help="do not write diagnosis_bag/ (the series as ROS 2 messages in MCAP, for Foxglove)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    return p


def _columns(names: list[str]) -> list[str]:
    from ..logs.diagnosis import DIAGNOSIS_SERIES

    return column_names([], [], names, declared=DIAGNOSIS_SERIES)


def _setup_lines(block: dict[str, Any] | None) -> None:
    """One line for a setup the data contradict, one for a frame the log names otherwise."""
    if block is None:
        return
    fid = block.get("frame_id")
    if fid is not None and not fid["agrees"]:
        log.warning(
            "fdi-diagnose: the log's wrench frame_id is %s, the config's sensor.frame %r",
            ", ".join(fid["log"]),
            fid["sensor.frame"],
        )
    if not block["ok"]:
        log.warning("fdi-diagnose: setup: %s", block["message"])


def _viewer_bag(
    args: argparse.Namespace, folder: RunFolder, robot: Any, series: dict, data: Any
) -> None:
    """diagnosis_bag/: the series as ROS 2 messages in MCAP on the log's own stamps, for a
    viewer beside the user's bag; without rosbags (the logs extra), one line instead."""
    if args.no_mcap:
        return
    try:
        import rosbags  # noqa: F401
    except ImportError:
        log.info("fdi-diagnose: no diagnosis_bag (pip install 'fdi-cobot[logs]' writes one)")
        return
    from ..logs.diagnosis_bag import write_diagnosis_bag

    n = len(series["t"])
    stamps = data.t if data.stamps is None else data.stamps
    write_diagnosis_bag(folder.path("diagnosis_bag"), robot, series, stamps[:n])


def _check(args: argparse.Namespace, setup: DiagnosisSetup) -> int:
    """The diagnosis in memory, for its first alarm (the samples after it are not the
    setup's evidence), and its setup block printed; nothing written."""
    from ..logs.diagnosis import diagnose
    from ..logs.files import read_log
    from ..model.sensor import SensorModel

    robot = setup.robot
    data = read_log(args.log, robot, SensorModel(robot, setup.sensor).columns, setup.log)
    d = diagnose(
        data, robot, setup.observer, setup.sensor, momentum=setup.momentum,
        torque=setup.log.torque,
    )  # fmt: skip
    block = d.summary["setup"]
    if block is None:  # interrupted
        raise KeyboardInterrupt
    _setup_lines(block)
    if block["ok"]:
        print(f"{data.source}: setup: {block['message']} ({block['samples']} slow samples)")
    return 0 if block["ok"] else 2


def run(args: argparse.Namespace) -> int:
    stem = Path(args.log).name.split(".")[0]
    out = Path(args.out or Path("runs") / f"diagnosis_{stem}")
    from ..config.diagnosis import load_diagnosis_config  # the heavy layers, once it runs

    setup = load_diagnosis_config(args.config, args.set)
    if args.check:
        return _check(args, setup)
    inputs = [Path(args.log), Path(args.config), *(setup.spec.files if setup.spec else ())]
    with RunFolder(out, inputs=inputs) as folder:  # checked and locked before the log is read
        return _diagnose_into(args, setup, folder)


def _diagnose_into(args: argparse.Namespace, setup: DiagnosisSetup, folder: RunFolder) -> int:
    from ..logs.diagnosis import diagnose
    from ..logs.files import read_log
    from ..model.sensor import SensorModel

    robot = setup.robot
    model = SensorModel(robot, setup.sensor)
    data = read_log(args.log, robot, model.columns, setup.log)
    names = robot.axis_names
    bar: Any = None
    if not args.no_progress and len(data.t) >= 20_000 and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(data.t), unit="sample", file=sys.stderr, leave=False)
    last = [0]

    def progress(done: int) -> None:
        if bar is not None:
            bar.update(done - last[0])
            last[0] = done

    try:
        d = diagnose(
            data,
            robot,
            setup.observer,
            setup.sensor,
            progress=progress,
            axis_names=names,
            momentum=setup.momentum,
            torque=setup.log.torque,
        )
    finally:
        if bar is not None:
            bar.close()
    summary = {
        "config": str(args.config),
        "robot": robot.describe(),
        "sensor_frame": setup.sensor.frame,
        "clock": {"kind": setup.log.clock, "period": setup.log.period},
        "fdi_version": __version__,
        "overrides": list(args.set),
        **d.summary,
    }
    with deferred_signals():
        write_npz(folder.path("diagnosis.npz"), d.series)
        write_csv(folder.path("diagnosis.csv"), d.series, _columns(names))
        _viewer_bag(args, folder, robot, d.series, data)
        summary["files"] = folder.files()
        write_json(folder.path("summary.json"), summary)
    s = d.summary
    det = "-" if s["detection_time"] is None else f"{s['detection_time']:.3f} s"
    w = ", ".join(f"{a} {v:.2f}" for a, v in zip(names, s["fault_estimate_final"], strict=True))
    health = "yes" if s["sensor_ok_final"] else "no"
    print(
        f"{data.source}: {s['samples']} samples over {s['duration']:.3f} s; detected: "
        f"{'yes' if s['detected'] else 'no'} ({det}); isolated: "
        f"{', '.join(s['isolated_axes']) or '-'}; w = [{w}] N; invalid samples "
        f"{s['invalid_samples']}, gaps {s['gaps']}, sensor ok: {health}; diagnosis: "
        f"{s['diagnosis']}" + (f" ({s['contact_link']})" if s["contact_link"] else "")
    )
    _setup_lines(s.get("setup"))
    if not d.completed:
        folder.publish()
        log.warning(
            "fdi-diagnose: interrupted; kept the %d samples done in %s", s["samples"], folder.out
        )
        raise KeyboardInterrupt
    if not args.no_plots:
        from ..figures.diagnosis import save_diagnosis

        try:
            save_diagnosis(d, folder.path(""), names)
        finally:  # the figures are extras: an interrupt among them keeps the diagnosis
            with deferred_signals():
                summary["files"] = folder.files()
                write_json(folder.path("summary.json"), summary)
            folder.publish()
    else:
        folder.publish()
    print(f"results in {folder.out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    console()
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return guarded("fdi-diagnose", lambda: run(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
