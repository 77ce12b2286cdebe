"""An observer's saved state: named arrays in an .npz file, read back only if they are what
the observer itself would write (docs/reliability.md, "Saved state").

``read_state`` refuses, in one ``FdiError`` line naming the file: a file that is not an
.npz archive (empty, truncated, another format), one whose arrays would inflate beyond
what the expected state holds (a small file can decompress to gigabytes), a missing or
foreign array. ``check_state`` then refuses a state of another observer (its
fingerprint), an array of another shape or type, and a value that is not finite where
the observer never leaves one (a NaN estimate would make every later estimate NaN).
Loading never uses pickle.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from ..core.errors import FdiError

__all__ = ["check_state", "fingerprint", "read_state"]

SLACK = 64 * 1024  # [bytes] the .npy headers and rounding, over the arrays' own bytes


def fingerprint(name: str, sizes: tuple[int, ...], params: Iterable[object]) -> np.ndarray:
    """What a saved state must match (32,) uint8: the arm's name and sizes and every
    parameter of the observer, hashed."""
    h = hashlib.sha256("|".join([name, *map(str, sizes)]).encode())
    for x in params:
        h.update(np.asarray(x, dtype=float).tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8).copy()


def read_state(path: str | os.PathLike[str], expected: Mapping[str, np.ndarray]) -> dict:
    """The arrays of the state file ``path``, checked against the sizes of ``expected``
    before anything is inflated."""
    p = Path(path)
    where = f"load_state: {p}"
    budget = sum(a.nbytes for a in expected.values()) + SLACK
    try:
        with zipfile.ZipFile(p) as z:
            inflated = sum(info.file_size for info in z.infolist())
            if inflated > budget:
                raise FdiError(
                    f"{where}: its arrays inflate to {inflated} bytes, expected a state of "
                    f"at most {budget}"
                )
        with np.load(p, allow_pickle=False) as z:
            unknown = sorted(set(z.files) - {f"{k}.npy" for k in expected} - set(expected))
            if unknown:
                raise FdiError(f"{where}: holds {', '.join(unknown)}, which no state has")
            return {k: z[k] for k in z.files}
    except FdiError:
        raise
    except OSError as exc:
        raise FdiError(f"{where}: cannot be read: {exc.strerror or exc}") from None
    except (EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise FdiError(f"{where}: not a state file of fdi ({text})") from None


def check_state(
    saved: Mapping[str, np.ndarray],
    expected: Mapping[str, np.ndarray],
    may_be_nan: Mapping[str, tuple[int, ...]],
) -> None:
    """Refuse a state that is not of this observer or holds impossible values. expected:
    the observer's own ``state_dict``; may_be_nan: the entries of an array that are NaN
    (or infinite) when the observer has not yet seen what fills them (a detection time,
    the last sample at a joint limit)."""
    missing = sorted(set(expected) - set(saved))
    if missing:
        raise FdiError(f"load_state_dict: missing {', '.join(missing)}")
    if not np.array_equal(np.asarray(saved["fingerprint"]), expected["fingerprint"]):
        raise FdiError(
            "load_state_dict: the state is of another observer (arm, sizes or "
            "parameters differ); it can only be restored into the same configuration"
        )
    for key, ref in expected.items():
        got = np.asarray(saved[key])
        if got.shape != ref.shape:
            raise FdiError(f"load_state_dict: {key} has shape {got.shape}, expected {ref.shape}")
        if got.dtype.kind != ref.dtype.kind:
            raise FdiError(f"load_state_dict: {key} has dtype {got.dtype}, expected {ref.dtype}")
        if key == "fingerprint":
            continue
        finite = np.isfinite(got)
        if got.ndim:
            finite.reshape(-1)[list(may_be_nan.get(key, ()))] = True
        if not np.all(finite):
            bad = np.flatnonzero(~finite.reshape(-1))[0]
            raise FdiError(
                f"load_state_dict: {key} holds {float(got.reshape(-1)[bad])} at index {bad}, "
                "expected a finite number"
            )
