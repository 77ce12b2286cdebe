"""Campaigns: many runs of one config over an operating envelope, on dask.distributed.

A campaign (``fdi.campaign.spec``) is cut into chunks of runs; a chunk is one task
(``fdi.campaign.chunks``): its configs are drawn on the worker, and its runs go through the
compiled engine on the worker's one thread. With no scheduler address, a
``LocalCluster`` is started on this machine's cores; with one, the chunks go to that
cluster (its workers need this fdi version and the URDF files at the same paths).
Finished chunks stream back and are written at once (``Store``), so Ctrl-C keeps them and
a re-run resumes. A run that fails is a row with its error.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import multiprocessing
import os
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .._version import __version__
from ..core.errors import ConfigError, FdiError
from ..core.signals import deferred_signals
from ..io.atomic import write_json
from ..io.run_folder import signal_received
from .chunks import detect_chunk, error_text, run_chunk
from .report import campaign_report
from .spec import CampaignSpec, load_campaign
from .store import Store

__all__ = ["CampaignResult", "campaign", "finish"]

log = logging.getLogger("fdi")
# dask starts each local worker by importing the caller's script again ("spawn")
MAIN_GUARD = (
    'call fdi.campaign under `if __name__ == "__main__":` (each local worker process '
    "starts by importing the script again)"
)


@dataclasses.dataclass(frozen=True)
class CampaignResult:
    """out: the folder; report: report.json's content; complete: every chunk finished;
    interrupted: Ctrl-C stopped it; chunks_run: the chunks this call executed (the others
    were already done); timings
    [s]: starting the cluster, the task phase (first submit to last result), stopping the
    cluster, drawing the configs and simulating (summed over the workers), writing the
    chunks (in the task phase), the final merge, report and figures, the wall time, and
    the number of workers."""

    out: Path
    report: dict[str, Any]
    complete: bool
    interrupted: bool
    chunks_run: int
    timings: dict[str, float]


CONNECT_TIMEOUT = 10.0  # [s] to reach an existing scheduler
_ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.-]+):(\d{1,5})$")


def check_scheduler(address: str) -> str:
    """A dask scheduler's address as ``[tcp://|tls://]host:port``, or a ConfigError."""
    m = _ADDRESS.match(address)
    if m is None or not 0 < int(m.group(3)) < 65536:
        raise ConfigError(
            f"--scheduler: got {address!r}, expected tcp://host:port (port 1 to 65535), as "
            "the scheduler prints it when it starts"
        )
    return address if m.group(1) else f"tcp://{address}"


def _connect(client_class: Any, address: str, given: str) -> Any:
    """A client of the scheduler at ``address``, or an FdiError within CONNECT_TIMEOUT and
    a few seconds: dask's own timeout does not cover a server that accepts the connection
    and never answers its handshake (an HTTP server waits for a request line for ever)."""
    got: dict[str, Any] = {}

    def connect() -> None:
        try:
            got["client"] = client_class(address, timeout=CONNECT_TIMEOUT)
        except BaseException as exc:  # refused, timed out, or a server that is not dask's
            got["error"] = exc

    worker = threading.Thread(target=connect, name="fdi-connect", daemon=True)
    worker.start()
    worker.join(CONNECT_TIMEOUT + 5.0)
    if "client" in got:
        return got["client"]
    exc = got.get("error")
    reason = "no answer" if exc is None else f"{type(exc).__name__}: {exc}"
    raise FdiError(
        f"--scheduler {given}: no dask scheduler answered within {CONNECT_TIMEOUT:g} s "
        f"({' '.join(reason.split())[:200]})"
    )


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    from dask.distributed import Client, LocalCluster

    if scheduler:
        client = _connect(Client, check_scheduler(scheduler), scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    from distributed.deploy.spec import SpecCluster

    n = workers or os.cpu_count() or 1
    before = set(SpecCluster._instances)
    client = None
    try:
        # an interrupt waits until the cluster is up (a few seconds): one that lands while a
        # worker process is being spawned leaves that child a traceback of its own (EOFError
        # on its start-up pipe) and the half-started cluster one in dask's exit hook
        with deferred_signals():
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # no fixed port: clusters side by side
                silence_logs=logging.ERROR,
                # scipy's OpenBLAS busy-waits a second thread on tiny SVDs: one worker, one core
                env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            )
            client = Client(cluster)
        yield client
    except RuntimeError as exc:
        if client is not None:  # the caller's error, not the cluster's start
            raise
        raise FdiError(  # a worker process that could not start
            f"fdi.campaign: the local cluster did not start ({exc}); if this came from a "
            f"script: {MAIN_GUARD}"
        ) from None
    finally:
        if client is not None:
            client.close()
        _close_quietly(set(SpecCluster._instances) - before, SpecCluster._instances)


def _close_quietly(clusters: set[Any], registry: Any) -> None:
    """Close the clusters this call started, and take them off dask's exit list.

    A cluster whose start failed is one that nothing returned: its workers that never
    started fail dask's own close (an ``AssertionError`` on ``Status.init``), and dask's
    exit hook would print that as a traceback after the command has said why it stopped.
    What could start is stopped here; the rest had no process."""
    for cluster in clusters:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)
        registry.discard(cluster)


def _run_tasks(
    client: Any,
    spec: CampaignSpec,
    store: Store,
    todo: dict[str, list[int]],
    progress: bool,
    timings: dict[str, float],
) -> tuple[bool, bool]:
    """Submit the chunks and write each as it finishes: (every chunk kept, interrupted)."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    if signal_received() is not None:  # an interrupt while the cluster started
        return False, True
    shared = client.scatter(spec, broadcast=True)
    tag = spec.fingerprint[:10]
    per = {"runs": len(spec.scenarios), "detect": 0}
    if spec.detectability is not None:
        per["detect"] = len(spec.detectability.directions)
    futures = {}
    total = 0
    for kind, chunks in todo.items():
        fn = run_chunk if kind == "runs" else detect_chunk
        for c in chunks:
            fut = client.submit(fn, shared, c, key=f"fdi-{kind}-{tag}-{c}", pure=False)
            futures[fut] = (kind, c)
            total += per[kind] * (len(spec.chunk_runs(c)) if kind == "runs" else 1)
    complete, interrupted = True, False
    bar = tqdm(total=total, unit="run", disable=not progress, smoothing=0.1, dynamic_ncols=True)
    try:
        for fut in as_completed(list(futures)):
            if signal_received() is not None:  # an interrupt dask's threads caught for it
                raise KeyboardInterrupt
            kind, c = futures.pop(fut)
            try:
                out = fut.result()
            except Exception as exc:  # the worker's process died, or a bug: resume retries
                log.error(
                    "fdi-campaign: %s chunk %d failed on its worker: %s", kind, c, error_text(exc)
                )
                complete = False
                continue
            if out["version"] != __version__:
                log.error(
                    "fdi-campaign: a worker runs fdi %s, this process %s; chunk %d not kept",
                    out["version"],
                    __version__,
                    c,
                )
                complete = False
                continue
            t0 = time.perf_counter()
            store.write_chunk(kind, c, out["rows"])
            timings["write"] += time.perf_counter() - t0
            timings["expand"] += out["expand"]
            timings["simulate"] += out["simulate"]
            bar.update(len(out["rows"]))
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        complete, interrupted = False, True
    finally:
        bar.close()
    return complete and not futures, interrupted


def campaign(
    spec: CampaignSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    plots: bool = True,
) -> CampaignResult:
    """Run (or resume) a campaign into ``out``: runs.parquet, report.json, figures, and
    detectability.parquet when the spec asks for a map. workers: local worker processes
    (default: the cores); scheduler: the address of an existing dask cluster instead."""
    start = time.perf_counter()
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        # this is a worker process importing the caller's unguarded script: stop it here,
        # with the reason, instead of starting a cluster from inside a worker
        raise FdiError(
            f"fdi.campaign: called while a worker process was starting: from a script, {MAIN_GUARD}"
        )
    spec = spec if isinstance(spec, CampaignSpec) else load_campaign(spec)
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise FdiError(f"workers: got {workers!r}, expected a positive integer")
    store = Store(Path(out), spec)
    store.open()
    todo = {"runs": [c for c in range(spec.chunks) if c not in store.done("runs")]}
    if spec.detectability is not None:
        grid = next(v for v in spec.vary if v.key == "initial.q")
        todo["detect"] = [p for p in range(len(grid.options)) if p not in store.done("detect")]
    keys = ("cluster_start", "tasks", "cluster_stop", "expand", "simulate", "write", "finalize")
    timings = dict.fromkeys(keys, 0.0)
    n_workers = 0
    complete, interrupted = True, False
    ran = sum(len(v) for v in todo.values())
    if ran:
        t0 = time.perf_counter()
        with _client(workers, scheduler) as client:
            n_workers = len(client.scheduler_info()["workers"])
            timings["cluster_start"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            complete, interrupted = _run_tasks(client, spec, store, todo, progress, timings)
            t0 = time.perf_counter()
            timings["tasks"] = t0 - t1
        timings["cluster_stop"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    report = finish(store, complete, plots)
    timings["finalize"] = time.perf_counter() - t0
    timings["wall"] = time.perf_counter() - start
    timings["workers"] = float(n_workers)
    return CampaignResult(Path(out), report, report["complete"], interrupted, ran, timings)


def finish(store: Store, complete: bool, plots: bool = True) -> dict[str, Any]:
    """Merge the finished chunks, write report.json and the figures; the report."""
    spec = store.spec
    table = store.merge("runs", "runs.parquet")
    rows = table.to_pylist() if table is not None else []
    detect = None
    if spec.detectability is not None:
        dt = store.merge("detect", "detectability.parquet")
        detect = dt.to_pylist() if dt is not None else []
    done = len({r["run"] for r in rows}) == spec.runs
    if detect is not None:
        grid = next(v for v in spec.vary if v.key == "initial.q")
        done = done and len({r["point"] for r in detect}) == len(grid.options)
    report = campaign_report(rows, spec, complete=complete and done, detect=detect)
    write_json(store.out / "report.json", report)
    if plots and rows:
        from .figures import campaign_figures

        campaign_figures(rows, detect, spec, store.out / "figures")
    return report
