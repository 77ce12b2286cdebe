"""``fdi-campaign``: a campaign of runs over an operating envelope, on dask.distributed.
Exit codes: 0 success, 1 runtime failure (or missing extras), 2 bad spec or arguments,
130 interrupted (the finished chunks are kept, and the same command resumes)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from ..core.errors import ConfigError, FdiError, ModelError
from ..io.run_folder import exit_code
from .console import Parser, console, log

__all__ = ["main"]

EXTRAS = "fdi-campaign needs dask.distributed, pyarrow and tqdm: pip install 'fdi-cobot[campaign]'"


def _parser() -> Parser:
    p = Parser(
        prog="fdi-campaign",
        description="Run a campaign spec: runs.parquet (one row per run and scenario), "
        "report.json (rates and percentiles with 95 % intervals) and figures. Re-running "
        "the same command resumes.",
    )
    p.add_argument("spec", metavar="SPEC.yaml", help="campaign spec (docs/campaigns.md)")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/campaigns/<spec>)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: cores)"
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing dask scheduler, tcp://host:8786"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--version", action="version", version=f"fdi {__version__}")
    return p


def table(report: dict[str, Any]) -> str:
    """The campaign per scenario, in a few columns: rates with their 95 % intervals,
    medians of the identification error [N] and the impedance error [mm]."""

    def rate(x: dict[str, Any] | None) -> str:
        if not x or x.get("value") is None:
            return "-"
        lo, hi = x["ci95"]
        return f"{x['value']:.3f} [{lo:.3f}, {hi:.3f}]"

    def median(x: dict[str, Any] | None, scale: float = 1.0) -> str:
        p50 = (x or {}).get("p50")
        return "-" if not p50 else f"{scale * p50['value']:.2f}"

    head = (
        f"{'scenario':<13} {'rows':>6} {'failed':>6}  {'false alarms':<22} "
        f"{'missed detections':<22} {'id. error p50 [N]':>17} {'imp. error p50 [mm]':>19}"
    )
    lines = [head]
    for name, sc in report["by_scenario"].items():
        lines.append(
            f"{name:<13} {sc['rows']:>6} {sc['failed']:>6}  {rate(sc['false_alarms']):<22} "
            f"{rate(sc.get('missed_detection_rate')):<22} "
            f"{median(sc.get('identification_error_N')):>17} "
            f"{median(sc['impedance_error_rms_after_fault_m'], 1e3):>19}"
        )
    return "\n".join(lines)


def _line(report: dict[str, Any]) -> str:
    def r(key: str) -> str:
        x = report.get(key) or {}
        if x.get("value") is None:
            return f"{key} -"
        lo, hi = x["ci95"]
        return f"{key} {x['value']:.3f} [{lo:.3f}, {hi:.3f}] ({x['k']}/{x['n']})"

    delay = (report.get("detection_delay_s") or {}).get("p50") or {}
    med = f"{1e3 * delay['value']:.1f} ms" if delay else "-"
    return (
        f"{report['runs_finished']}/{report['runs']} runs, {report['failed_rows']} failed rows; "
        f"{r('false_alarm_rate')}; {r('missed_detection_rate')}; median delay {med}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    console()
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.workers is not None and args.workers < 1:
        log.error(
            "fdi-campaign: error: --workers: got %d, expected a positive integer", args.workers
        )
        return 2
    try:
        from ..campaign.runner import campaign
        from ..campaign.spec import load_campaign
    except ImportError as exc:
        log.error("%s (%s)", EXTRAS, exc)
        return 1
    try:
        from ..campaign.runner import check_scheduler

        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        spec = load_campaign(args.spec)
    except (ConfigError, ModelError) as exc:
        log.error("fdi-campaign: error: %s", exc)
        return 2
    out = Path(args.out or Path("runs") / "campaigns" / spec.name)
    try:
        result = campaign(
            spec,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.no_progress,
            plots=not args.no_plots,
        )
    except ConfigError as exc:  # e.g. --out holds another campaign
        log.error("fdi-campaign: error: %s", exc)
        return 2
    except KeyboardInterrupt as exc:
        log.warning("fdi-campaign: interrupted; finished chunks are kept in %s", out)
        return exit_code(exc)
    except FdiError as exc:
        log.error("fdi-campaign: error: %s", exc)
        return 1
    print(_line(result.report))
    print(table(result.report))
    t = result.timings
    print(
        f"wall {t['wall']:.1f} s on {t['workers']:.0f} workers: simulate "
        f"{t.get('simulate', 0.0):.1f} s of worker time, write {t.get('write', 0.0):.1f} s"
    )
    if not result.complete:
        log.warning("fdi-campaign: not every chunk finished; run the same command to resume")
        return exit_code(KeyboardInterrupt()) if result.interrupted else 1
    print(f"results in {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
