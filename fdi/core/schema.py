"""Strict readers for configuration values: every error names the key path, the value and
what was expected. Every record's and kind's ``parse`` uses them; this module reads
already-parsed mappings and imports no YAML library."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any, overload

import numpy as np

from .errors import ConfigError

__all__ = ["REQUIRED", "Section", "format_value", "number"]

_REQUIRED = object()
REQUIRED = _REQUIRED  # pass as a default to make a key required


def format_value(value: Any) -> str:
    """A value for an error message, cut to 80 characters."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class Section:
    """One mapping of the config, read key by key; ``done()`` refuses what was not read."""

    def __init__(self, data: Any, path: str, base: Path | None = None) -> None:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{path or 'config'}: got {format_value(data)}, expected a mapping")
        self.data = data
        self.path = path
        self.base = base
        self._read: set[str] = set()
        self._known: list[str] = []

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = _REQUIRED) -> Any:
        self._known.append(name)
        if name in self.data:
            self._read.add(name)
            return self.data[name]
        if default is _REQUIRED:
            raise ConfigError(f"{self.key(name)}: missing, a value is required")
        return default

    def section(self, name: str, required: bool = True) -> Section:
        data = self.raw(name, _REQUIRED if required else None)
        return Section(data, self.key(name), self.base)

    def done(self) -> None:
        self._known.extend(self._read)
        for name in self.data:
            if name not in self._read:
                known = sorted(set(self._known))
                near = difflib.get_close_matches(str(name), known, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise ConfigError(
                    f"{self.key(str(name))}: unknown key{hint} (valid keys: {', '.join(known)})"
                )

    # -- scalars ---------------------------------------------------------------------------
    def number(
        self,
        name: str,
        default: Any = _REQUIRED,
        *,
        positive: bool = False,
        nonneg: bool = False,
    ) -> float:
        value = self.raw(name, default)
        return number(value, self.key(name), positive=positive, nonneg=nonneg)

    def optional_number(self, name: str, *, positive: bool = False) -> float | None:
        value = self.raw(name, None)
        return None if value is None else number(value, self.key(name), positive=positive)

    def integer(self, name: str, default: Any = _REQUIRED, *, minimum: int = 0) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(
                f"{self.key(name)}: got {format_value(value)}, expected an integer >= {minimum}"
            )
        return value

    def boolean(self, name: str, default: Any = _REQUIRED) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise ConfigError(
                f"{self.key(name)}: got {format_value(value)}, expected true or false"
            )
        return value

    def choice(self, name: str, options: Iterable[str], default: Any = _REQUIRED) -> str:
        options = tuple(options)
        value = self.raw(name, default)
        if isinstance(value, bool):
            raise ConfigError(
                f"{self.key(name)}: got {value!r} (YAML reads yes/no/on/off as booleans), "
                f"expected one of {', '.join(options)}"
            )
        if value not in options:
            near = difflib.get_close_matches(str(value), options, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ConfigError(
                f"{self.key(name)}: got {format_value(value)}, expected one of "
                f"{', '.join(options)}{hint}"
            )
        return value

    @overload
    def string(self, name: str) -> str: ...
    @overload
    def string(self, name: str, default: str) -> str: ...
    @overload
    def string(self, name: str, default: None) -> str | None: ...

    def string(self, name: str, default: Any = _REQUIRED) -> str | None:
        """A non-empty string; None only when ``default`` is None and the key is absent."""
        value = self.raw(name, default)
        if value is None:
            return None
        if not isinstance(value, str) or not value:
            raise ConfigError(
                f"{self.key(name)}: got {format_value(value)}, expected a non-empty string"
            )
        return value

    def strings(self, name: str, default: Any = _REQUIRED) -> tuple[str, ...]:
        value = self.raw(name, default)
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise ConfigError(
                f"{self.key(name)}: got {format_value(value)}, expected a list of names"
            )
        return tuple(value)

    # -- arrays ----------------------------------------------------------------------------
    def vector(
        self,
        name: str,
        size: int,
        default: Any = _REQUIRED,
        *,
        positive: bool = False,
        nonneg: bool = False,
        broadcast: bool = True,
    ) -> np.ndarray:
        """A vector of ``size``; a scalar is broadcast when ``broadcast``."""
        value = self.raw(name, default)
        key = self.key(name)
        if broadcast and not isinstance(value, list):
            x = number(value, key, positive=positive, nonneg=nonneg)
            return _frozen(np.full(size, x))
        if not isinstance(value, list) or len(value) != size:
            what = "a number or " if broadcast else ""
            raise ConfigError(
                f"{key}: got {format_value(value)}, expected {what}a list of {size} numbers"
            )
        out = [
            number(v, f"{key}[{i}]", positive=positive, nonneg=nonneg) for i, v in enumerate(value)
        ]
        return _frozen(np.array(out, dtype=float))

    def matrix(
        self, name: str, size: int, default: Any = _REQUIRED, *, diagonal: bool = False
    ) -> np.ndarray:
        """A symmetric positive-definite (size, size) matrix.

        Written as a scalar (times identity), a list (the diagonal) or a nested list.
        """
        value = self.raw(name, default)
        key = self.key(name)
        if not isinstance(value, list):
            mat = np.eye(size) * number(value, key)
        elif value and all(isinstance(row, list) for row in value):
            if len(value) != size or any(len(row) != size for row in value):
                raise ConfigError(
                    f"{key}: got {format_value(value)}, expected a {size}x{size} nested list, "
                    f"a list of {size} diagonal entries or a scalar"
                )
            mat = np.array(
                [
                    [number(v, f"{key}[{i}][{j}]") for j, v in enumerate(r)]
                    for i, r in enumerate(value)
                ]
            )
        elif len(value) == size:
            mat = np.diag([number(v, f"{key}[{i}]") for i, v in enumerate(value)])
        else:
            raise ConfigError(
                f"{key}: got {format_value(value)}, expected {size} diagonal entries, a "
                f"{size}x{size} nested list or a scalar"
            )
        if not np.allclose(mat, mat.T, rtol=1e-12, atol=1e-12):
            raise ConfigError(f"{key}: got {mat.tolist()}, expected a symmetric matrix")
        if diagonal and np.count_nonzero(mat - np.diag(np.diag(mat))):
            raise ConfigError(f"{key}: got {mat.tolist()}, expected a diagonal matrix")
        eig = np.linalg.eigvalsh(mat)
        if eig.min() <= 0:
            raise ConfigError(
                f"{key}: got {format_value(value)} with smallest eigenvalue {eig.min():.6g}, "
                "expected a positive-definite matrix"
            )
        return _frozen(mat)


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def number(value: Any, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            raise ConfigError(
                f"{key}: got the string {value!r}, expected a number; YAML reads a number with "
                "an exponent as a string unless it has a decimal point and a signed exponent: "
                "write 1.0e-3 or 1.0e+6, not 1e-3 or 1.0e6"
            )
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key}: got {format_value(value)}, expected a number")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{key}: got {value!r}, expected a finite number")
    if positive and x <= 0:
        raise ConfigError(f"{key}: got {value!r}, expected a number > 0")
    if nonneg and x < 0:
        raise ConfigError(f"{key}: got {value!r}, expected a number >= 0")
    return x
