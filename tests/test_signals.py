"""docs/reliability.md's promise about signals, on a busy machine: SIGINT or SIGTERM at any
moment (while numpy, Pinocchio or numba load, while llvmlite compiles, while a campaign's
cluster starts or runs) ends the command with 130 or 143 and at most one line, never a
traceback, never 0. Two processes spin beside each command, as a loaded machine's would."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import CONFIGS

REAL = CONFIGS / "reyes_kelly.yaml"


@pytest.fixture
def busy():
    """Two CPU hogs for the test's length: the machine of a loaded CI runner."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield
    for h in hogs:
        h.kill()
        h.wait()


def _command(entry: str, *args: str) -> list[str]:
    code = (
        f"import sys; from fdi.cli.entry import {entry}; sys.argv[0] = 'fdi-{entry}'; "
        f"sys.exit({entry}())"
    )
    return [sys.executable, "-c", code, *args]


def _handles_sigterm(pid: int) -> bool:
    """The process catches SIGTERM: fdi's entry point has installed its handlers (the
    interpreter's own start-up, before any of fdi runs, is the documented exception)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True  # gone already: the signal is sent, and the test sees what it did
    caught = int(next(ln for ln in status.splitlines() if ln.startswith("SigCgt:")).split()[1], 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def _signalled(cmd: list[str], sig: int, delay: float, cwd: Path) -> tuple[int, str]:
    """Start cmd, wait until fdi handles signals, then ``delay`` [s] more, and signal it."""
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=cwd
    )
    deadline = time.monotonic() + 60
    while not _handles_sigterm(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    return proc.returncode, err


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
# [s] after the handlers are in: while numpy and Pinocchio load, numba loads its cache or
# compiles, the runs go
@pytest.mark.parametrize("delay", [0.0, 0.4, 1.5])
def test_a_signal_on_a_busy_machine_is_one_line_and_its_exit_code(sig, code, delay, busy, tmp_path):
    out = tmp_path / "run"
    cmd = _command("sim", "--robot", str(REAL), "--out", str(out), "--no-plots")
    rc, err = _signalled(cmd, sig, delay, tmp_path)
    assert rc == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run.partial")]


SIGTERM_AS_HANDLERS_GO_IN = """
import os, signal, sys
real = signal.signal

def then_sigterm(sig, handler):  # SIGTERM the moment its handler is in, before SIGINT's
    before = real(sig, handler)
    if sig == signal.SIGTERM:
        os.kill(os.getpid(), signal.SIGTERM)
    return before

signal.signal = then_sigterm
from fdi.cli.entry import sim
sys.argv[0] = "fdi-sim"
sys.exit(sim())
"""


def test_a_sigterm_while_the_handlers_go_in_is_143_and_one_line(tmp_path):
    # the race a 0 s delay on a busy machine hit now and then, made certain
    cmd = [sys.executable, "-c", SIGTERM_AS_HANDLERS_GO_IN, "--robot", str(REAL)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 143, done.stderr
    assert done.stderr == "fdi-sim: interrupted\n"


def test_ctrl_c_while_a_campaign_starts_on_a_busy_machine_is_130(busy, tmp_path):
    pytest.importorskip("dask.distributed")
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"base: {REAL}\nruns: 8\nchunk: 1\nset: {{simulation.horizon: 2.0}}\n")
    cmd = _command("campaign", str(spec), "--out", str(tmp_path / "o"), "--workers", "1")
    rc, err = _signalled([*cmd, "--no-progress", "--no-plots"], signal.SIGINT, 2.5, tmp_path)
    assert rc == 130, err
    assert "Traceback" not in err, err


HALF_STARTED = """
import os, signal, sys, threading, time
from distributed.deploy.spec import SpecCluster
from fdi.campaign.runner import _client

def interrupt_once_a_worker_exists():
    # the half-started state: the cluster has made its worker, which has not started
    while not any(getattr(c, "_created", None) for c in list(SpecCluster._instances)):
        time.sleep(0.001)
    os.kill(os.getpid(), signal.SIGINT)

if __name__ == "__main__":
    threading.Thread(target=interrupt_once_a_worker_exists, daemon=True).start()
    try:
        with _client(1, None):
            time.sleep(30)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\\n")
"""


def test_an_interrupt_inside_the_cluster_start_leaves_no_exit_traceback(tmp_path):
    """dask's exit hook closes every cluster it knows; a half-started one fails that close
    (AssertionError: Status.init), printed after the command said it was interrupted."""
    pytest.importorskip("dask.distributed")
    script = tmp_path / "half_started.py"
    script.write_text(HALF_STARTED)
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().splitlines() == ["interrupted"], done.stderr


HELD_IMPORT = """
import os, signal, sys

class Kick:  # SIGTERM at the very start of numba's import
    def find_spec(self, name, path=None, target=None):
        if name == "numba":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGTERM)
        return None

def stop(signum, frame):
    raise KeyboardInterrupt

signal.signal(signal.SIGTERM, stop)
sys.meta_path.insert(0, Kick())
try:
    import fdi.core.jit
except KeyboardInterrupt:
    numba = sys.modules.get("numba")
    print("after" if numba is not None and hasattr(numba, "njit") else "inside")
"""


def test_a_signal_during_numbas_import_waits_for_the_import_to_end():
    # numba's C extensions print an interrupted import's error themselves (PyErr_Print,
    # the extra line a busy CI run saw): the signal is held until numba has loaded
    proc = subprocess.run(
        [sys.executable, "-c", HELD_IMPORT], capture_output=True, text=True, timeout=120
    )
    assert proc.stdout.strip() == "after", proc.stdout + proc.stderr
    assert proc.stderr == ""
