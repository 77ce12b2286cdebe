"""Campaigns: spec validation, reproducible draws, a real LocalCluster and a separate
scheduler and worker, failed runs as rows, resume, Ctrl-C, and the report's statistics."""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import binom

import fdi
from fdi.campaign.report import percentiles, wilson
from fdi.campaign.runner import campaign
from fdi.campaign.spec import load_campaign
from fdi.campaign.store import summary_columns
from fdi.cli.campaign import main as campaign_main
from fdi.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "configs" / "reyes_kelly.yaml"
TIMING = {"wall_time_s", "realtime_factor"}  # the only columns that may differ between hosts

SMALL = f"""
base: {BASE}
runs: 4
seed: 38
chunk: 2
set:
  simulation.horizon: 2.3
vary:
  initial.q: {{grid: {{low: [-0.5, 1.5], high: [0.0, 1.5], num: [2, 1]}}}}
  fault.value: {{uniform: [[-15, -15], [15, 15]]}}
  controller.kp: {{choice: [5000.0, 5000.0, 5000.0, 1.0e+9]}}
  observer.isolation: {{normal: [0.5, 1.0]}}
detectability:
  directions: [[1, 0]]
  window: 0.1
  tolerance: 0.2
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(path: Path) -> list[dict]:
    return [
        {k: v for k, v in r.items() if k not in TIMING} for r in pq.read_table(path).to_pylist()
    ]


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    ) as c:
        yield c.scheduler_address


@pytest.fixture(scope="module")
def small(tmp_path_factory, cluster):
    """The small campaign, run once on the two-worker LocalCluster."""
    tmp = tmp_path_factory.mktemp("campaign")
    spec = load_campaign(_spec(tmp, SMALL.replace("runs: 4", "runs: 8")))
    result = campaign(spec, tmp / "out", scheduler=cluster)
    return spec, result, tmp


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            "runz: 5",
            "runz: unknown key; did you mean 'runs'? (valid keys: base, chunk, "
            "detectability, ideal, runs, scenarios, seed, set, vary)",
        ),
        (
            "vary: {fault.value: {uniformm: [0, 1]}}",
            "vary.fault.value: got distribution "
            "'uniformm', expected one of uniform, normal, choice, grid, values",
        ),
        (
            "vary: {fault.value: {uniform: [[0, 1], [0, 0]]}}",
            "vary.fault.value.uniform: got low [0.0, 1.0] above high [0.0, 0.0]",
        ),
        (
            "vary: {fault.value: {normal: [[0, 1], [1, -2]]}}",
            "vary.fault.value.normal: got std [1.0, -2.0], expected std >= 0",
        ),
        (
            "vary: {observer.gama: {choice: [1.0]}}",
            "vary.observer.gama: 1.0: observer.gama: unknown key; did you mean 'gamma'?",
        ),
        (
            "vary: {simulation.dt: {uniform: [-0.001, 0.001]}}",
            "vary.simulation.dt: -0.001: simulation.dt: got -0.001, expected a number > 0",
        ),
        (
            "vary: {fault.value: {uniform: [[0, 0, 0], [1, 1, 1]]}}",
            "vary.fault.value: [0.0, 0.0, 0.0]: fault.value: got [0.0, 0.0, 0.0], expected a "
            "number or a list of 2 numbers",
        ),
        (
            "runs: 5\nvary: {initial.q: {values: [[0.1, 1.0], [0.2, 1.0]]}}",
            "runs: got 5, expected a multiple of the 2 points of the grids and value lists in vary",
        ),
        (
            "vary: {initial.q: {uniform: [[0, 1], [1, 2]]}}\ndetectability: {directions: [[1, 0]]}",
            "detectability: needs initial.q varied on a grid of a 2-joint arm; got n = 2 and "
            "initial.q not on a grid",
        ),
        (
            "vary: {fault.value: 3}",
            "vary.fault.value: got 3, expected one of {uniform: ..., "
            "normal: ..., choice: ..., grid: ..., values: ...}",
        ),
        (
            "scenarios: [healthy, faulty]",
            "scenarios: got 'faulty', expected some of healthy, fault, accommodated",
        ),
        ("scenarios: []", "scenarios: got [], expected some of healthy, fault, accommodated"),
        ("runs: 1000000000000", "runs: got 1000000000000, expected at most 1000000 runs"),
        (
            "runs: 1000000\nchunk: 1",
            "chunk: 1 runs per task make 1000000 tasks of 1000000 runs, expected at most 100000",
        ),
    ],
)
def test_a_bad_spec_is_refused_naming_the_key(tmp_path, body, message):
    path = _spec(tmp_path, f"base: {BASE}\n{body}\n")
    with pytest.raises(ConfigError) as err:
        load_campaign(path)
    assert str(err.value).startswith(message)


def test_a_run_is_reproducible_from_its_index_and_the_seed_alone(tmp_path):
    text = f"""
base: {BASE}
runs: {{runs}}
seed: 3
chunk: {{chunk}}
vary:
  initial.q: {{{{grid: {{{{low: [-1.0, 0.5], high: [1.0, 2.5], num: [3, 2]}}}}}}}}
  fault.value: {{{{uniform: [[-15, -10], [15, 10]]}}}}
  interaction.amplitude: {{{{choice: [10, 30, 50]}}}}
"""
    a = load_campaign(_spec(tmp_path, text.format(runs=12, chunk=5), "a.yaml"))
    b = load_campaign(_spec(tmp_path, text.format(runs=60, chunk=7), "b.yaml"))
    grid = [[q1, q2] for q1 in (-1.0, 0.0, 1.0) for q2 in (0.5, 2.5)]
    seeds = set()
    for i in range(12):
        (va, sa), (vb, sb) = a.draw(i), b.draw(i)
        assert va == vb and sa == sb  # neither the number of runs nor the chunks matter
        assert va["initial.q"] == grid[i % 6]
        assert -15 <= va["fault.value"][0] <= 15 and -10 <= va["fault.value"][1] <= 10
        assert va["interaction.amplitude"] in (10, 30, 50)
        seeds.add(sa)
    assert len(seeds) == 12
    cfg, values, seed = a.config(4)
    assert cfg.simulation.seed == seed
    np.testing.assert_array_equal(cfg.fault.value, values["fault.value"])


def test_a_campaign_on_a_local_cluster_gives_the_runs_alone(small):
    spec, result, _ = small
    assert result.complete and result.timings["workers"] == 2.0
    rows = _rows(result.out / "runs.parquet")
    assert [(r["run"], r["scenario"]) for r in rows] == [
        (i, s) for i in range(8) for s in ("healthy", "fault", "accommodated")
    ]
    # each row is the run simulated alone, from its index and the campaign seed
    clean = sorted({r["run"] for r in rows} - {r["run"] for r in rows if r["error"] is not None})
    assert len(clean) >= 2
    for i in clean[:2]:
        cfg, _, _ = spec.config(i)
        for r in [r for r in rows if r["run"] == i]:
            # the fields of no flat column (the diagnosis' changes, the declarations) as JSON
            alone = summary_columns(
                fdi.simulate(cfg, r["scenario"], record=False).summary.to_dict()
            )
            assert {k: r[k] for k in alone if k not in TIMING} == {
                k: v for k, v in alone.items() if k not in TIMING
            }
    report = json.loads((result.out / "report.json").read_text())
    healthy = [r for r in rows if r["scenario"] == "healthy" and r["error"] is None]
    fa = report["false_alarm_rate"]
    assert (fa["k"], fa["n"]) == (sum(r["false_alarms"] > 0 for r in healthy), len(healthy))
    for name in ("detection_delay.png", "identification_error.png", "detectability_map.png"):
        assert (result.out / "figures" / name).stat().st_size > 0


def test_a_failed_run_is_a_row_with_its_error(small):
    spec, result, _ = small
    rows = _rows(result.out / "runs.parquet")
    draws = {i: spec.draw(i)[0] for i in range(spec.runs)}
    diverging = {i for i, v in draws.items() if v["controller.kp"] == 1.0e9}
    refused = {i for i, v in draws.items() if v["observer.isolation"] < 0}
    assert diverging and refused  # the spec draws both kinds of failure
    for i in diverging - refused:
        for r in [r for r in rows if r["run"] == i]:
            assert r["error"].startswith(f"{r['scenario']}: the state became non-finite at t = ")
            assert r["samples"] > 0  # the summary of what ran is kept
    for i in refused:
        for r in [r for r in rows if r["run"] == i]:
            assert r["error"].startswith("observer.isolation: got -"), r["error"]
    assert all(r["error"] is None for r in rows if r["run"] not in diverging | refused)
    assert result.report["failed_runs"] == len(diverging | refused)


def test_the_detectability_map_is_the_minimum_detectable_bias_per_posture(small):
    _, result, _ = small
    table = pq.read_table(result.out / "detectability.parquet").to_pylist()
    assert [(r["q1"], r["q2"]) for r in table] == [(-0.5, 1.5), (0.0, 1.5)]
    for r in table:
        cfg = fdi.load_config(BASE, [f"initial.q=[{r['q1']}, {r['q2']}]"])
        alone = fdi.minimum_detectable_bias(cfg, [[1.0, 0.0]], window=0.1, tolerance=0.2, workers=1)
        assert r["minimum_detectable_bias"] == alone[0]


def test_a_resume_runs_only_the_missing_chunks(small, cluster):
    spec, result, tmp = small
    out = tmp / "resumed"
    shutil.copytree(result.out, out)
    (out / "chunks" / "runs-00002.parquet").unlink()
    (out / "runs.parquet").unlink()
    again = campaign(spec, out, scheduler=cluster)
    assert again.chunks_run == 1 and again.complete
    assert _rows(out / "runs.parquet") == _rows(result.out / "runs.parquet")
    changed = load_campaign(_spec(tmp, SMALL.replace("seed: 38", "seed: 39"), "changed.yaml"))
    with pytest.raises(ConfigError) as err:
        campaign(changed, out, scheduler=cluster)
    assert str(err.value) == (
        f"--out {out}: holds the results of another campaign (its spec, its base config or "
        "the fdi version differ from this one); give another --out, or remove the folder to "
        "start again"
    )


def test_a_scheduler_and_a_worker_in_their_own_processes_give_the_same_results(small):
    spec, result, tmp = small
    from dask.distributed import Client

    dask = shutil.which(
        "dask", path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"
    )
    assert dask is not None, "the dask command comes with dask.distributed"
    sched_file = tmp / "scheduler.json"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    procs = [
        subprocess.Popen(
            [
                dask,
                "scheduler",
                "--scheduler-file",
                str(sched_file),
                "--port",
                "0",
                "--no-dashboard",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        procs.append(
            subprocess.Popen(
                [
                    dask,
                    "worker",
                    "--scheduler-file",
                    str(sched_file),
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        address = json.loads(sched_file.read_text())["address"]
        with Client(address) as client:
            client.wait_for_workers(1, timeout=120)
        remote = campaign(spec, tmp / "remote", scheduler=address, plots=False)
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=30)
    assert remote.complete and remote.timings["workers"] == 1.0
    assert _rows(tmp / "remote" / "runs.parquet") == _rows(result.out / "runs.parquet")


def test_ctrl_c_keeps_the_finished_chunks_and_the_same_command_resumes(tmp_path):
    text = SMALL.replace("runs: 4", "runs: 48").replace("chunk: 2", "chunk: 1")
    text = text.replace("horizon: 2.3", "horizon: 6.0")  # a few seconds of chunks to stop
    text = text.split("detectability:")[0]
    spec = _spec(tmp_path, text)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "fdi.cli.campaign",
        str(spec),
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
        "--no-plots",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and len(list((out / "chunks").glob("runs-*.json"))) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    kept = len(list((out / "chunks").glob("runs-*.json")))
    assert proc.returncode == 130, err
    assert 2 <= kept < 48
    assert "interrupted" in err or "resume" in err
    finished = pq.read_table(out / "runs.parquet")
    assert finished.num_rows == 3 * kept
    report = json.loads((out / "report.json").read_text())
    assert report["complete"] is False and report["runs_finished"] == kept
    resumed = campaign(load_campaign(spec), out, workers=1, plots=False)
    assert resumed.chunks_run == 48 - kept and resumed.complete


def test_a_bad_spec_exits_2_with_one_line(tmp_path, capsys):
    path = _spec(tmp_path, f"base: {BASE}\nruns: 0\n")
    assert campaign_main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == (
        "fdi-campaign: error: runs: got 0, expected an integer >= 1"
    )


def test_wilson_interval_matches_its_closed_form():
    # 0 of 10: the upper end is z^2 / (n + z^2)
    z2 = 1.959963984540054**2
    assert wilson(0, 10) == (0.0, pytest.approx(z2 / (10 + z2), rel=1e-12))
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.236593090512564, rel=1e-9)
    assert hi == pytest.approx(0.763406909487436, rel=1e-9)


def test_percentile_intervals_cover_the_true_percentile():
    rng = np.random.default_rng(11)
    n, trials = 60, 2000
    covered = {50: 0, 90: 0}
    for _ in range(trials):
        p = percentiles(rng.uniform(size=n), ps=(50, 90))
        for q in covered:
            lo, hi = p[f"p{q}"]["ci95"]
            covered[q] += (lo is None or lo <= q / 100) and (hi is None or q / 100 <= hi)
    for q, k in covered.items():
        # the interval is exact-or-conservative: at least 95 %, within sampling error
        assert k / trials >= 0.95 - 3 * np.sqrt(0.95 * 0.05 / trials), q
    # and for a sample this size its ends are the binomial order statistics
    x = np.arange(1.0, n + 1)
    p50 = percentiles(x, ps=(50,))["p50"]
    assert p50["ci95"] == [float(binom.ppf(0.025, n, 0.5)), float(binom.ppf(0.975, n, 0.5)) + 1]


def test_the_simulator_does_not_import_the_campaign_libraries():
    code = (
        "import sys, fdi, fdi.sim, fdi.sim.batch, fdi.cli; fdi.load_config; "
        "print([m for m in ('dask', 'distributed', 'pyarrow', 'tqdm') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_without_the_campaign_extras_the_cli_says_what_to_install(tmp_path):
    code = (
        "import sys; sys.modules['pyarrow'] = None; from fdi.cli.campaign import main; "
        f"sys.exit(main([{str(tmp_path / 'x.yaml')!r}]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1
    assert out.stderr.startswith(
        "fdi-campaign needs dask.distributed, pyarrow and tqdm: pip install 'fdi-cobot[campaign]'"
    )


@pytest.mark.parametrize(
    "path", sorted((ROOT / "configs" / "campaigns").glob("*.yaml")), ids=lambda p: p.stem
)
def test_the_shipped_campaigns_load(path):
    spec = load_campaign(path)
    assert spec.runs >= 500 and spec.runs % spec.points == 0
    assert spec.scenarios == ("healthy", "fault", "accommodated")


def test_the_plot_functions_draw_into_a_given_axes_and_return_handles():
    import matplotlib.pyplot as plt

    from fdi.campaign.figures import plot_detectability_map, plot_histogram, plot_rate_vs_size

    fig, axs = plt.subplots(1, 3)
    # (q1, q2) = (0, 0), (1, 0), (0, 1), (1, 1); no bias up to the maximum at (1, 0)
    mesh = plot_detectability_map([0, 1, 0, 1], [0, 0, 1, 1], [2.0, np.inf, 5.0, 40.0], axs[0])
    assert mesh.axes is axs[0] and (mesh.norm.vmin, mesh.norm.vmax) == (2.0, 40.0)
    assert [t.get_text() for t in axs[0].texts] == ["2", "none", "5", "40"]
    # log bins from 1 ms: the delays under it land in the first bin
    counts, edges, _ = plot_histogram([0.0, 0.5, 10.0, 300.0], "delay [ms]", axs[1], 4, "ms", 1.0)
    assert axs[1].get_xscale() == "log" and edges[0] == 1.0
    assert counts.tolist() == [2.0, 1.0, 0.0, 1.0]
    bars = plot_rate_vs_size([1.0, 1.0, 9.0, 9.0], [True, False, False, False], "miss", axs[2], 2)
    assert bars.lines[0].get_ydata().tolist() == [0.5, 0.0]
    plt.close(fig)


def test_an_unguarded_script_is_told_to_use_the_main_guard(tmp_path):
    # dask starts each local worker by importing the script again: without the guard, the
    # worker would call fdi.campaign itself; both processes must say why, in one line
    spec = _spec(tmp_path, SMALL)
    script = tmp_path / "unguarded.py"
    script.write_text(
        f"import fdi\nfdi.campaign({str(spec)!r}, {str(tmp_path / 'o')!r}, workers=1)\n"
    )
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert out.returncode != 0
    guard = 'call fdi.campaign under `if __name__ == "__main__":`'
    assert f"fdi.campaign: called while a worker process was starting: from a script, {guard}" in (
        out.stderr
    )
    assert (
        out.stderr.rstrip()
        .splitlines()[-1]
        .endswith(
            f"if this came from a script: {guard} (each local worker process starts by importing "
            "the script again)"
        )
    )


# -- a store that was damaged, or inputs that changed, between a run and its resume ----------
def _damaged_copy(result, tmp: Path, name: str) -> Path:
    out = tmp / name
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(result.out, out)
    (out / "runs.parquet").unlink()
    return out


@pytest.mark.parametrize("damage", ["truncated", "another chunk's rows", "no sidecar"])
def test_a_damaged_chunk_runs_again_and_the_rows_are_an_uninterrupted_runs(
    damage, small, cluster, caplog
):
    spec, result, tmp = small
    out = _damaged_copy(result, tmp, f"damaged-{damage}")
    chunks = out / "chunks"
    if damage == "truncated":
        data = (chunks / "runs-00001.parquet").read_bytes()
        (chunks / "runs-00001.parquet").write_bytes(data[: len(data) // 2])
        why = "does not match its checksum (truncated or edited)"
    elif damage == "another chunk's rows":  # chunk 0's file and record copied over chunk 1's
        for ext in ("parquet", "json"):
            shutil.copy(chunks / f"runs-00000.{ext}", chunks / f"runs-00001.{ext}")
        why = "holds rows of another chunk"
    else:
        (chunks / "runs-00001.json").unlink()  # killed between the chunk and its record
        why = "has no record of its checksum (it was not written whole)"
    with caplog.at_level(logging.WARNING, logger="fdi"):
        again = campaign(spec, out, scheduler=cluster, plots=False)
    assert f"fdi-campaign: chunk runs-00001 {why}; it runs again" in caplog.text
    assert again.chunks_run == 1 and again.complete
    assert _rows(out / "runs.parquet") == _rows(result.out / "runs.parquet")


def test_a_urdf_edited_between_a_run_and_its_resume_is_refused_naming_it(tmp_path, cluster):
    urdf = tmp_path / "arm.urdf"
    shutil.copy(ROOT / "robots" / "reyes_kelly.urdf", urdf)
    base = tmp_path / "base.yaml"
    base.write_text(BASE.read_text().replace("../robots/reyes_kelly.urdf", str(urdf)))
    text = f"base: {base}\nruns: 2\nchunk: 1\nset:\n  simulation.horizon: 0.3\n"
    text += "  fault.onset: 0.1\nscenarios: [fault]\n"
    spec = _spec(tmp_path, text)
    out = tmp_path / "out"
    first = campaign(load_campaign(spec), out, scheduler=cluster, plots=False)
    assert first.complete
    urdf.write_text(urdf.read_text().replace('mass value="3.880"', 'mass value="4.880"'))
    with pytest.raises(ConfigError) as err:
        campaign(load_campaign(spec), out, scheduler=cluster, plots=False)
    assert str(err.value) == (
        f"--out {out}: holds the results of another campaign ({urdf} changed since it "
        "started, and a resume would mix its results with the new file's); give another "
        "--out, or remove the folder to start again"
    )


@pytest.mark.parametrize(
    "address", ["localhost", "tcp://localhost", "tcp://host:99999", "http://x:1", "a b:1"]
)
def test_a_scheduler_address_that_is_not_one_is_refused_before_anything(address, tmp_path, capsys):
    spec = _spec(tmp_path, f"base: {BASE}\nruns: 1\n")
    rc = campaign_main([str(spec), "--out", str(tmp_path / "o"), "--scheduler", address])
    assert rc == 2
    assert capsys.readouterr().err.strip() == (
        f"fdi-campaign: error: --scheduler: got {address!r}, expected tcp://host:port (port 1 "
        "to 65535), as the scheduler prints it when it starts"
    )
    assert not (tmp_path / "o").exists()


def test_a_scheduler_address_that_is_an_http_server_is_one_line_in_bounded_time(tmp_path, capsys):
    import http.server
    import threading

    # threads of their own: a handler waiting for a request line dask never sends must not
    # keep the test from shutting the server down
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    spec = _spec(tmp_path, f"base: {BASE}\nruns: 1\nset: {{simulation.horizon: 0.1}}\n")
    address = f"tcp://127.0.0.1:{server.server_address[1]}"
    start = time.monotonic()
    try:
        rc = campaign_main([str(spec), "--out", str(tmp_path / "o"), "--scheduler", address])
    finally:
        server.shutdown()
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith(f"fdi-campaign: error: --scheduler {address}: no dask scheduler")
    assert time.monotonic() - start < 30  # [s]: the connection's timeout, not dask's hours


def test_the_console_summary_is_a_short_table(small):
    from fdi.cli.campaign import table

    _, result, _ = small
    lines = table(result.report).splitlines()
    assert lines[0].split() == [
        "scenario", "rows", "failed", "false", "alarms", "missed", "detections", "id.",
        "error", "p50", "[N]", "imp.", "error", "p50", "[mm]",
    ]  # fmt: skip
    assert [line.split()[0] for line in lines[1:]] == ["healthy", "fault", "accommodated"]
    by = result.report["by_scenario"]
    for line, (name, sc) in zip(lines[1:], by.items(), strict=True):
        assert line.split()[1:3] == [str(sc["rows"]), str(sc["failed"])], name
    assert lines[1].split()[-2] == "-"  # a healthy run has no identification error
    assert len({len(line) for line in lines}) == 1  # the columns line up


def test_fdi_campaign_stays_the_function_once_its_package_is_imported(tmp_path):
    # this module imported fdi.campaign.spec, which binds the package to fdi.campaign
    assert fdi.campaign.__name__ == "fdi.campaign"
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError) as e:
        fdi.campaign(missing, tmp_path / "out")
    assert str(e.value) == f"config file not found: {str(missing)!r}"
