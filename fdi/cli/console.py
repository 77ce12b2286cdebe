"""What every fdi command shares on the console: an argument parser whose errors are one
line and exit 2, diagnostics as bare lines on stderr, and the exit-code promise
(docs/reliability.md): 2 and one line for bad input, 1 and one line for a runtime failure,
130 or 143 on SIGINT or SIGTERM, never a traceback."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from typing import NoReturn, TextIO

from ..core.errors import ConfigError, FdiError, LogError, ModelError
from ..io.run_folder import FolderError, exit_code

__all__ = ["BAD_INPUT", "Parser", "console", "guarded", "log", "one_line"]

log = logging.getLogger("fdi")

# what a user gave wrong: a config, a model, a log, an output folder
BAD_INPUT: tuple[type[BaseException], ...] = (ConfigError, ModelError, LogError, FolderError)


class Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line (no usage block) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        log.error("%s: error: %s", self.prog, message)
        raise SystemExit(2)


class _Stderr(logging.StreamHandler):
    """A handler writing bare lines to whatever sys.stderr is at the time of each record."""

    def __init__(self) -> None:
        super().__init__()
        self.setFormatter(logging.Formatter("%(message)s"))

    @property  # a live view of sys.stderr where the base class has a field
    def stream(self) -> TextIO:
        return sys.stderr

    @stream.setter
    def stream(self, value: TextIO) -> None:
        pass


def console() -> None:
    """Diagnostics go through logging; on the console they are bare lines on stderr."""
    logger = logging.getLogger("fdi")
    if not any(isinstance(h, _Stderr) for h in logger.handlers):
        logger.addHandler(_Stderr())
        logger.setLevel(logging.INFO)
        logger.propagate = False


def guarded(
    prog: str, work: Callable[[], int], bad_input: tuple[type[BaseException], ...] = BAD_INPUT
) -> int:
    """``work()``'s exit code, with the promise kept for whatever it raises: an error is
    one line, however many its message had."""
    try:
        return work()
    except bad_input as exc:
        log.error("%s: error: %s", prog, one_line(exc))
        return 2
    except KeyboardInterrupt as exc:
        return exit_code(exc)
    except FdiError as exc:
        log.error("%s: error: %s", prog, one_line(exc))
        return 1
    except OSError as exc:  # a full disk, a file gone from under the run: the system's words
        log.error("%s: error: %s", prog, one_line(exc))
        return 1


def one_line(exc: BaseException) -> str:
    """An exception's message on one line; an OSError as 'file: the system's reason'."""
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        text = str(exc)
    return " ".join(text.split())
