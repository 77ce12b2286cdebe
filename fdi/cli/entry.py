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
    from ..io.run_folder import exit_code, terminate_as_interrupt

    terminate_as_interrupt()
    try:
        return int(getattr(importlib.import_module(module, "fdi"), func)())
    except KeyboardInterrupt as exc:
        sys.stderr.write(f"{prog}: interrupted\n")
        return exit_code(exc)
    except BrokenPipeError:
        # the reader is gone: later flushes of stdout (at exit) must not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a program ended by the pipe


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
