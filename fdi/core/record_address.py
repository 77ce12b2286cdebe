"""A record handed to a compiled entry by the address of its value, not array by array.

numba's Python entry of a kernel unboxes each array of its record arguments: for the
loop's run, 289 arrays and 53 numbers, a CPython wrapper as large as a kernel. It cost
4.4 s of LLVM's passes in the paper's first compile, besides numba's Python to build it
and its share of the module passes and machine code (docs/engine.md, "The first
compile"), and numba's dispatch types the whole record again on every call.

``pack`` writes the record's value once, in numba's own layout (its data model and
LLVM's target data: for an array its meminfo, parent, size, item size, data pointer,
shape and strides), into a buffer that keeps the record alive; ``record_at`` reads it
back inside a kernel. So the entry takes an address, a count and the record's numba type,
and its wrapper unboxes three values. The kernels write into the record's arrays in
place, as before: the buffer holds their data pointers, not copies. The meminfo and
parent are left null: fdi's kernels run without reference counting and box nothing.
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple

import numpy as np

from .errors import FdiError
from .signals import deferred_signals

with deferred_signals():
    import numba
    from numba._dispatcher import compute_fingerprint
    from numba.core import types
    from numba.core.registry import cpu_target
    from numba.extending import intrinsic

__all__ = ["Packed", "pack", "record_at"]


class Packed(NamedTuple):
    """A record's value in numba's layout: ``address`` of ``buffer`` [bytes], its numba
    ``type``, and the ``record`` whose arrays the value points into (kept alive here)."""

    address: int
    type: Any
    buffer: np.ndarray  # (bytes,) uint8
    record: tuple[Any, ...]


@intrinsic
def record_at(typingctx: Any, address: Any, record_type: Any) -> Any:
    """Inside a kernel: the record of numba type ``record_type`` whose value is at
    ``address`` (an int from ``pack``)."""
    ty = record_type.instance_type

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ptr = builder.inttoptr(args[0], context.get_value_type(ty).as_pointer())
        return builder.load(ptr)

    return ty(address, record_type), codegen


# numba's fingerprint of a value (what its dispatcher types arguments by, in C) -> its
# type: numba.typeof of a run takes 6.5 ms, the fingerprint 45 us (measured here)
_types: dict[bytes, Any] = {}


def _type_of(record: tuple[Any, ...]) -> Any:
    try:
        key = compute_fingerprint(record)
    except (ValueError, TypeError):  # a value numba's fingerprint does not cover
        return numba.typeof(record)
    ty = _types.get(key)
    if ty is None:
        ty = _types[key] = numba.typeof(record)
    return ty


# each leaf of a record type, in order: (offset [bytes], its struct format, is an array)
_plans: dict[Any, tuple[list[tuple[int, str, bool]], int]] = {}


def _plan(ty: Any) -> tuple[list[tuple[int, str, bool]], int]:
    plan = _plans.get(ty)
    if plan is not None:
        return plan
    ctx = cpu_target.target_context
    td = ctx.target_data
    leaves: list[tuple[int, str, bool]] = []

    def walk(ty: Any, lt: Any, offset: int, where: str) -> None:
        t: Any = ty  # numba's type classes declare few of their attributes
        if isinstance(ty, (types.UniTuple, types.NamedUniTuple)):
            size = lt.element.get_abi_size(td)
            for i in range(t.count):
                walk(t.dtype, lt.element, offset + i * size, f"{where}[{i}]")
        elif isinstance(ty, types.BaseTuple):
            for i, member in enumerate(t.types):
                walk(member, lt.elements[i], offset + lt.get_element_offset(td, i), f"{where}[{i}]")
        elif isinstance(ty, types.Array):
            # meminfo, parent, nitems, itemsize, data, shape, strides (numba's ArrayModel)
            leaves.append((offset, f"<{5 + 2 * t.ndim}q", True))
        elif isinstance(ty, types.Float) and t.bitwidth == 64:
            leaves.append((offset, "<d", False))
        elif isinstance(ty, types.Integer) and t.bitwidth == 64:
            leaves.append((offset, "<q" if t.signed else "<Q", False))
        elif isinstance(ty, types.Boolean):
            leaves.append((offset, "<?", False))
        else:
            raise FdiError(
                f"record{where}: a {t} cannot be passed by address; expected arrays, "
                "64-bit numbers, bools and records of them"
            )

    value_type = ctx.get_value_type(ty)
    walk(ty, value_type, 0, "")
    plan = _plans[ty] = (leaves, ctx.get_abi_sizeof(value_type))
    return plan


def _leaves(value: Any, out: list[Any]) -> None:
    if isinstance(value, tuple):
        for member in value:
            _leaves(member, out)
    else:
        out.append(value)


def pack(record: tuple[Any, ...]) -> Packed:
    """``record``'s value in numba's layout, for an entry that reads it by ``record_at``."""
    ty = _type_of(record)
    leaves, size = _plan(ty)
    values: list[Any] = []
    _leaves(record, values)
    buffer = np.zeros(size, np.uint8)
    view = buffer.data
    for (offset, fmt, is_array), v in zip(leaves, values, strict=True):
        if is_array:
            struct.pack_into(
                fmt, view, offset, 0, 0, v.size, v.itemsize, v.ctypes.data, *v.shape, *v.strides
            )
        else:
            struct.pack_into(fmt, view, offset, v)
    return Packed(int(buffer.ctypes.data), ty, buffer, record)
