"""Writing results: every file is written to a temporary name and renamed into place, so a
reader (or a Ctrl-C) never sees half a file. summary.json is rewritten after each scenario,
so an interrupted run keeps the scenarios it finished."""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import os
import secrets
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write", "write_csv", "write_json", "write_npz"]


def _open_new(path: Path) -> tuple[int, str]:
    """A new file beside ``path`` with a fresh name, created with the permissions of any
    new file (0666 less the umask), not mkstemp's owner-only 0600: results are often read
    by others (a shared folder, a web server)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        tmp = str(path.parent / f".{path.name}.{secrets.token_hex(6)}")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue


def atomic_write(
    path: Path, write: Callable[[io.BufferedWriter], object], *, replace: bool = True
) -> Path:
    """Call ``write(f)`` on a temporary file beside ``path``, then put it at ``path``: by a
    rename over what is there, or, with ``replace`` False, by a link that fails if anything
    is there (FileExistsError), with no moment at which a file could be lost."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _open_new(path)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        if replace:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)
            os.unlink(tmp)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if np.isfinite(x) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    """JSON with NaN and inf written as null (JSON has neither)."""
    text = json.dumps(_jsonable(dict(data)), indent=2, allow_nan=False) + "\n"
    return atomic_write(path, lambda f: f.write(text.encode()))


def write_npz(path: Path, series: Mapping[str, np.ndarray]) -> Path:
    arrays = {str(k): np.asarray(v) for k, v in series.items()}
    # numpy's stub types the keywords as allow_pickle's: a name of ours can be neither
    return atomic_write(path, lambda f: np.savez_compressed(f, **arrays))  # type: ignore[arg-type]


def write_csv(path: Path, series: Mapping[str, np.ndarray], names: Sequence[str]) -> Path:
    """One column per scalar series and per vector component, named by ``names``
    (``fdi.core.series.column_names``); floats at full precision (the shortest text that reads
    back to the same double), booleans as 0/1; gzip-compressed when ``path`` ends in .gz."""
    cols: list[np.ndarray] = []
    kinds: list[bool] = []
    for arr in series.values():
        a = np.asarray(arr)
        for c in a.reshape(len(a), -1).T if a.ndim > 1 else (a,):
            cols.append(c)
            kinds.append(a.dtype == bool)
    if len(names) != len(cols):
        raise ValueError(f"write_csv: {len(names)} names for {len(cols)} columns")
    rows = len(cols[0]) if cols else 0
    lists = [c.astype(int).tolist() if b else c.tolist() for c, b in zip(cols, kinds, strict=True)]

    def write(raw: io.BufferedWriter) -> None:
        # mtime=0: the same data gives the same bytes
        z = gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) if Path(path).suffix == ".gz" else None
        f = z or raw
        f.write((",".join(names) + "\n").encode())
        for i in range(rows):
            f.write((",".join(repr(col[i]) for col in lists) + "\n").encode())
        if z is not None:
            z.close()

    return atomic_write(path, write)
