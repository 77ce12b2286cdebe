"""Writing results: every file is written to a temporary name and renamed into place, so a
reader (or a Ctrl-C) never sees half a file. summary.json is rewritten after each scenario,
so an interrupted run keeps the scenarios it finished."""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write", "write_csv", "write_json", "write_npz"]


def atomic_write(path: Path, write: Callable[[io.BufferedWriter], None]) -> Path:
    """Call ``write(f)`` on a temporary file beside ``path``, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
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
    return atomic_write(path, lambda f: np.savez_compressed(f, **series))


def _columns(series: Mapping[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    names: list[str] = []
    cols: list[np.ndarray] = []
    for key, arr in series.items():
        a = np.asarray(arr, dtype=float)
        if a.ndim == 1:
            names.append(key)
            cols.append(a)
        else:
            for i in range(a.shape[1]):
                names.append(f"{key}_{i}")
                cols.append(a[:, i])
    return names, np.column_stack(cols) if cols else np.zeros((0, 0))


def write_csv(path: Path, series: Mapping[str, np.ndarray]) -> Path:
    """One column per scalar series and per vector component (``q_0``, ``q_1``, ...)."""
    names, table = _columns(series)

    def write(f: io.BufferedWriter) -> None:
        np.savetxt(f, table, delimiter=",", header=",".join(names), comments="", fmt="%.9g")

    return atomic_write(path, write)
