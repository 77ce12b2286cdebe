"""SIGINT and SIGTERM held back while a piece of work must not be cut: a finished file
being written (``fdi.io.run_folder``), a campaign's chunk, numba's import (whose C
extensions print an interrupted import's error themselves, ``fdi.core.jit``).
docs/reliability.md lists the guarantees."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["deferred_signals"]


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done, then act as they would have.

    Python runs signal handlers in the main thread whichever thread the system delivered
    the signal to, so a thread's signal mask would not defer them: the handlers are
    swapped for one that notes the signal, and the noted one is acted on at the end.
    """
    noted: list[signal.Signals] = []
    sigs = (signal.SIGINT, signal.SIGTERM)
    try:
        old = {
            s: signal.signal(s, lambda signum, frame: noted.append(signal.Signals(signum)))
            for s in sigs
        }
    except ValueError:  # not the main thread: signals are not seen here anyway
        yield
        return
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if noted:
            handler = old[noted[0]]
            if callable(handler):
                handler(noted[0], None)
            elif handler == signal.SIG_DFL:  # the default: the system's own action
                signal.raise_signal(noted[0])
