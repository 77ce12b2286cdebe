"""Frozen records with value semantics: the one dataclass decorator of fdi's parameters.

A record is a frozen dataclass whose arrays are read-only. Records compare by value
(arrays elementwise), hash consistently with that, and stay read-only after pickling, so
they can be dictionary keys (a robot cache) and cross process boundaries (campaign
workers).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

if TYPE_CHECKING:
    from typing_extensions import dataclass_transform
else:  # only the type checker reads it: at run time the decorator is ``record`` itself

    def dataclass_transform(**_: object) -> Any:
        return lambda f: f


__all__ = ["frozen_array", "record"]

T = TypeVar("T")


def frozen_array(value: Any, dtype: Any = float) -> np.ndarray:
    """A read-only copy of ``value`` as an array (the caller's array is left writable)."""
    a = np.array(value, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


def _key(value: Any) -> Any:
    """A hashable stand-in for a field value, equal exactly when the values are equal."""
    if isinstance(value, np.ndarray):
        # + 0.0 maps -0.0 to 0.0, which compares equal and must hash equal
        data = value + 0.0 if value.dtype.kind == "f" else value
        return (value.shape, value.dtype.str, np.ascontiguousarray(data).tobytes())
    if isinstance(value, (list, tuple)):
        return tuple(_key(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((k, _key(v)) for k, v in value.items()))
    return value


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.shape == b.shape
            and a.dtype == b.dtype
            and bool(np.array_equal(a, b))
        )
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


@dataclass_transform(frozen_default=True, eq_default=False)
def record(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass with value equality, hashing and read-only arrays."""
    user_post_init: Callable[..., None] | None = cls.__dict__.get("__post_init__")

    def __post_init__(self: Any) -> None:
        for name in names:
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.flags.writeable:
                object.__setattr__(self, name, frozen_array(value, value.dtype))
        if user_post_init is not None:
            user_post_init(self)

    def __eq__(self: Any, other: Any) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return all(_equal(getattr(self, n), getattr(other, n)) for n in names)

    def __hash__(self: Any) -> int:
        return hash((self.__class__.__qualname__, *(_key(getattr(self, n)) for n in names)))

    def __setstate__(self: Any, state: dict[str, Any]) -> None:
        # unpickled arrays come back writable: freeze them again
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    # __post_init__ must exist before dataclass() writes __init__, which calls it
    # the decorator writes the dunder methods of a class it does not know statically
    cls.__post_init__ = __post_init__  # type: ignore[attr-defined]
    cls = dataclasses.dataclass(frozen=True, eq=False)(cls)
    names = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
    cls.__eq__ = __eq__  # type: ignore[method-assign]
    cls.__hash__ = __hash__  # type: ignore[method-assign]
    cls.__setstate__ = __setstate__  # type: ignore[attr-defined]
    return cls
