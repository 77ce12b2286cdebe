"""An output folder that holds one run as a whole, whatever happens while it is written.

A run writes into a private folder beside its ``--out`` (``.<name>.partial-<hex>``), each
file atomically, and publishes it at the end by renaming: a reader sees the previous run,
or this one, never a mix (for the instant between the two renames, no folder). An
interrupted run publishes what it finished, and its summary says so. A lock beside the
folder (``.<name>.lock``, an advisory lock the system releases when the process dies) keeps
a second run out; a run that was killed leaves only hidden leftovers, which the next run
removes. A folder that holds anything but an earlier run of fdi is never replaced.

``fdi.core.signals.deferred_signals`` holds SIGINT and SIGTERM while a finished piece is
written, so an interrupt lands between pieces; ``Interrupted`` is raised for SIGTERM as
KeyboardInterrupt is for SIGINT. docs/reliability.md lists the guarantees.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import importlib.util
import json
import os
import secrets
import shutil
import signal
import stat
import sys
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from ..core.errors import FdiError
from ..core.signals import deferred_signals

# not POSIX: no lock, the rest holds
fcntl = importlib.import_module("fcntl") if importlib.util.find_spec("fcntl") else None

__all__ = [
    "FolderError",
    "Interrupted",
    "RunFolder",
    "exit_code",
    "signal_received",
    "terminate_as_interrupt",
]


class FolderError(FdiError):
    """An output folder that cannot take a run: a file, unwritable, foreign, or in use."""


class Interrupted(KeyboardInterrupt):
    """SIGTERM, raised where Python raises KeyboardInterrupt for SIGINT."""

    signum = signal.SIGTERM


_last_signal = [int(signal.SIGINT)]  # the signal behind the latest interrupt
_received: list[int] = []  # every SIGINT or SIGTERM the handler saw, in order
_hooked: list[bool] = []  # the unraisable hook is in place


def exit_code(exc: BaseException) -> int:
    """130 for SIGINT (Ctrl-C), 143 for SIGTERM: 128 + the signal's number (an interrupt
    caught and raised again on the way keeps its signal)."""
    return 128 + int(getattr(exc, "signum", None) or _last_signal[0])


def _interrupt(signum: int, frame: FrameType | None) -> None:
    _last_signal[0] = signum
    _received.append(signum)
    raise Interrupted() if signum == signal.SIGTERM else KeyboardInterrupt()


def signal_received() -> int | None:
    """The first SIGINT or SIGTERM seen since ``terminate_as_interrupt``, or None. A library
    may catch the interrupt raised for it (one that wraps every error of its import, one
    whose callback swallows exceptions): this still says a signal asked the command to
    stop."""
    return _received[0] if _received else None


def _unraisable(hook: Any) -> Any:
    def unraisable(info: Any) -> None:
        # an interrupt raised where Python cannot raise it (a callback, a destructor) is
        # "ignored" with a traceback: it is noted (signal_received), and the command ends
        # with its code; say nothing more of it
        if isinstance(info.exc_value, KeyboardInterrupt) and _received:
            return
        hook(info)

    return unraisable


def terminate_as_interrupt() -> None:
    """From now on SIGTERM raises ``Interrupted`` (a KeyboardInterrupt) in the main thread,
    and both it and SIGINT are remembered for the exit code."""
    if not _hooked:
        sys.unraisablehook = _unraisable(sys.unraisablehook)
        _hooked.append(True)
    with contextlib.suppress(ValueError):  # not the main thread: leave the handlers alone
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, _interrupt)


def _is_fdi_run(folder: Path) -> bool:
    """An earlier run of fdi: its summary.json says which fdi wrote it."""
    try:
        data = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and "fdi_version" in data


class RunFolder:
    """The output folder ``out`` of one run. Use as a context manager: entering checks the
    folder, takes the lock and makes the private folder; ``path(name)`` is where a file of
    the run is written; ``publish()`` puts the run in place; leaving without publishing
    removes the private folder, and leaving releases the lock."""

    def __init__(
        self,
        out: str | os.PathLike[str],
        what: str = "--out",
        inputs: Sequence[str | os.PathLike[str]] = (),
    ) -> None:
        """out: the folder; what: how the user named it (for messages); inputs: the files
        the run reads, which the folder may not hold (a run replaces its folder whole)."""
        self.out = Path(out)
        self.what = what
        self.inputs = tuple(Path(p) for p in inputs)
        self._lock_fd: int | None = None
        self.staging: Path | None = None

    # -- checks --------------------------------------------------------------------------------
    def check(self) -> None:
        """Refuse, before anything is computed, a folder that cannot take the run."""
        out, what = self.out, self.what
        if out.is_symlink():
            # publishing replaces the folder: the link would be replaced, not what it names
            broken = "" if out.exists() else " (broken)"
            raise FolderError(f"{what}: {out} is a symbolic link{broken}; give the folder itself")
        if out.exists() and not out.is_dir():
            raise FolderError(f"{what}: {out} is a file, expected a folder (new or an fdi run's)")
        if out.is_dir() and any(out.iterdir()) and not _is_fdi_run(out):
            raise FolderError(
                f"{what}: {out} holds files that are not a run of fdi; give a new or empty "
                "folder (a run replaces the folder it writes)"
            )
        # realpath, not resolve: it never raises, on a symlink loop either
        where = Path(os.path.realpath(out))
        for path in self.inputs:
            real = Path(os.path.realpath(path))
            if real == where or where in real.parents:
                raise FolderError(
                    f"{what}: {out} holds {path}, an input of this run; a run replaces its "
                    "folder whole: choose another folder"
                )
        parent = out.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FolderError(f"{what}: cannot make {parent}: {exc.strerror or exc}") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise FolderError(f"{what}: {parent} is not writable")

    def __enter__(self) -> RunFolder:
        self.check()
        self._lock()
        self._remove_leftovers()
        self.staging = self.out.parent / f".{self.out.name}.partial-{secrets.token_hex(4)}"
        try:
            self.staging.mkdir()
        except OSError as exc:
            self._unlock()
            raise FolderError(f"{self.what}: cannot write in {self.out.parent}: {exc}") from None
        return self

    def __exit__(self, *exc: object) -> None:
        with deferred_signals():
            if self.staging is not None:
                shutil.rmtree(self.staging, ignore_errors=True)
                self.staging = None
            self._unlock()

    def _lock(self) -> None:
        if fcntl is None:  # pragma: no cover
            return
        lock = self.out.parent / f".{self.out.name}.lock"
        # never through a link, never blocking on a FIFO: a lock path planted by someone else
        # must not make fdi write into a file it names
        flags = os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC
        try:
            fd = os.open(lock, flags | getattr(os, "O_NOFOLLOW", 0), 0o666)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise FolderError(
                    f"{self.what}: the lock {lock} is a symbolic link, which fdi does not "
                    "follow; remove it"
                ) from None
            raise FolderError(
                f"{self.what}: cannot make the lock {lock}: {exc.strerror or exc}"
            ) from None
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_nlink > 1:
            os.close(fd)
            what = "a hard link to another file" if info.st_nlink > 1 else "not a regular file"
            raise FolderError(
                f"{self.what}: the lock {lock} is {what}, which fdi does not write; remove it"
            )
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise FolderError(
                f"{self.what}: {self.out} is being written by another fdi run (process "
                f"{holder}); wait for it, or choose another folder"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._lock_fd = fd

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the lock; the file stays, harmless and hidden
            self._lock_fd = None

    def _remove_leftovers(self) -> None:
        """What a killed run of this folder left (only ever under the lock)."""
        for p in self.out.parent.glob(f".{self.out.name}.*-*"):
            if p.name.startswith((f".{self.out.name}.partial-", f".{self.out.name}.old-")):
                shutil.rmtree(p, ignore_errors=True)

    # -- writing -------------------------------------------------------------------------------
    def path(self, name: str) -> Path:
        """Where the run's file ``name`` is written (in the private folder)."""
        if self.staging is None:
            raise FdiError("RunFolder.path: the folder is not open")
        return self.staging / name

    def files(self) -> list[str]:
        """The run's files written so far, summary.json aside (each written whole)."""
        if self.staging is None:
            raise FdiError("RunFolder.files: the folder is not open")
        return sorted(p.name for p in self.staging.iterdir() if p.name != "summary.json")

    def publish(self) -> Path:
        """Put the run in place of ``out``, whole; signals wait until it is done."""
        if self.staging is None:
            raise FdiError("RunFolder.publish: the folder is not open")
        with deferred_signals():
            old = None
            if self.out.exists():
                old = self.out.parent / f".{self.out.name}.old-{secrets.token_hex(4)}"
                os.rename(self.out, old)
            os.rename(self.staging, self.out)
            self.staging = None
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        return self.out
