"""Kinds: the variants of one concept (a fault profile, a threshold, ...) as small classes.

A kind is a frozen record holding only its own fields. It parses itself from a config
section, refusing what it does not use, and encodes itself as a float64 parameter vector
for the concept's compiled kernel, which branches on the kind's ``code``. A registry per
concept finds a kind by its config name, so adding a kind is one class, registered with
``@REGISTRY.register``, plus its branch in the concept's kernel, in the same module. A
name no registry holds is refused when the config is read; a code no kernel handles
raises in the kernel: no kind is ever silently replaced by another.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, ClassVar, Generic, NamedTuple, TypeVar

import numpy as np

from .errors import ConfigError

if TYPE_CHECKING:
    from typing_extensions import Self

    from .schema import Section

__all__ = ["Dims", "Kind", "Registry"]


class Dims(NamedTuple):
    """What a kind may need to know of the arm when it is parsed.

    n: joint velocities (nv); m: task axes; nq: configuration size; angular: the task
    indices of rotation entries (empty for a translational task).
    """

    n: int
    m: int
    nq: int
    angular: tuple[int, ...] = ()


class Kind:
    """Base of every kind: ``kind`` is its config name, ``code`` its kernel branch."""

    kind: ClassVar[str]
    code: ClassVar[int]

    @classmethod
    def parse(cls, sec: Section, dims: Dims) -> Self:
        """Read this kind's keys from ``sec`` (its ``kind`` key is already read)."""
        raise NotImplementedError

    def params(self) -> np.ndarray:
        """The float64 parameter vector the concept's kernel reads for this kind."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """The kind as plain data (for summary.json and campaign tables)."""
        out: dict[str, Any] = {"kind": self.kind}
        for name, value in vars(self).items():
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


K = TypeVar("K", bound=Kind)


class Registry(Generic[K]):
    """The kinds of one concept, by config name and by kernel code."""

    def __init__(self, concept: str) -> None:
        self.concept = concept
        self._by_name: dict[str, type[K]] = {}
        self._by_code: dict[int, type[K]] = {}

    def register(self, cls: type[K]) -> type[K]:
        name, code = cls.kind, cls.code
        if name in self._by_name or code in self._by_code:
            raise TypeError(f"{self.concept} kind {name!r} (code {code}) is registered twice")
        for method in ("parse", "params"):
            if getattr(cls, method) is getattr(Kind, method):
                raise TypeError(f"{self.concept} kind {name!r} does not define {method}")
        self._by_name[name] = cls
        self._by_code[code] = cls
        return cls

    def names(self) -> tuple[str, ...]:
        return tuple(self._by_name)

    def __iter__(self) -> Iterator[type[K]]:
        return iter(self._by_name.values())

    def __getitem__(self, name: str) -> type[K]:
        try:
            return self._by_name[name]
        except KeyError:
            near = difflib.get_close_matches(str(name), self._by_name, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ConfigError(
                f"{self.concept}: unknown kind {name!r}, expected one of "
                f"{', '.join(self._by_name)}{hint}"
            ) from None

    def parse(self, sec: Section, dims: Dims, default: str | None = None) -> K:
        """The kind named by ``sec``'s ``kind`` key, parsed; unknown keys are refused."""
        names = self.names()
        name = sec.choice("kind", names) if default is None else sec.choice("kind", names, default)
        cls = self._by_name[name]
        kind = cls.parse(sec, dims)
        own = getattr(cls, "keys", ())
        for key in sec.data:
            if (
                key != "kind"
                and key not in own
                and any(key in getattr(k, "keys", ()) for k in self)
            ):
                raise ConfigError(
                    f"{sec.key(key)}: not used by kind {name!r}; its keys are: "
                    + (", ".join(own) or "none")
                )
        sec.done()
        return kind
