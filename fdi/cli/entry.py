"""The console scripts. Each installs the signal handling before anything heavy is
imported, so that Ctrl-C or SIGTERM at any moment, even while fdi, Pinocchio and numba
load, ends with one line and exit 130 (SIGINT) or 143 (SIGTERM), never a traceback. A
reader that closes the pipe early (``fdi-robots | head``) ends the output quietly."""

from __future__ import annotations

import importlib
import os
import sys

__all__ = ["campaign", "diagnose", "init", "robots", "sim"]


def _run(prog: str, module: str, func: str) -> int:
    from ..io.run_folder import exit_code, signal_received, terminate_as_interrupt

    try:
        # inside the try: a SIGTERM that comes once its handler is in, while the SIGINT
        # handler goes in, is an interrupt like any later one
        terminate_as_interrupt()
        code = int(getattr(importlib.import_module(module, "fdi"), func)())
    except KeyboardInterrupt as exc:
        sys.stderr.write(f"{prog}: interrupted\n")
        return exit_code(exc)
    except BrokenPipeError:
        # the reader is gone: later flushes of stdout (at exit) must not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a program ended by the pipe
    except BaseException:
        if signal_received() is None:
            raise
        code = 0  # an error a library made of the interrupt (numpy's import does): said below
    sig = signal_received()
    if sig is not None and code < 128:
        # the command ended as if no signal came (a library caught the interrupt): it still
        # ends as the signal asked, with one line
        sys.stderr.write(f"{prog}: interrupted\n")
        return 128 + sig
    return code


def sim() -> int:
    return _run("fdi-sim", ".cli.sim", "main")


def robots() -> int:
    return _run("fdi-robots", ".cli.robots", "main")


def campaign() -> int:
    return _run("fdi-campaign", ".cli.campaign", "main")


def diagnose() -> int:
    return _run("fdi-diagnose", ".cli.diagnose", "main")


def init() -> int:
    return _run("fdi-init", ".cli.init", "main")
