"""numba's lowering of ``a[i]`` and ``a[i] = x``, made lean while it lowers fdi's kernels.

numba lowers each read or write of one element of an array through a helper structure:
it stores the array's whole value (pointer, size, shape, strides: seven words for a
vector) in a stack slot, reads the shape back twice and the strides once, wraps a
negative index, and only then computes the element's address. LLVM's SROA and
instcombine take all of that apart again, and building it is numba's costliest lowering
in the paper's first compile: 1,859 element accesses, some 10 % of numba's Python time in
a profile here (docs/engine.md, "The first compile").

Inside fdi's compiles (``fdi.core.codegen.inside``), an element of a C-contiguous array
indexed by one integer per dimension is read and written straight from the array's value
instead: the data pointer and the shape are taken from it, a signed index is wrapped as
numba wraps it (``i + n`` where ``i < 0``), the offset is the same row-major sum, and the
load and store are numba's own (``load_item``, ``store_item``, with its alignment). The
results are the same to the bit; a test compares both lowerings on every index type. Any
other access (slices, other layouts, bounds checking on, numba's compiles of other code)
is numba's.
"""

from __future__ import annotations

from typing import Any

from . import codegen
from .signals import deferred_signals

with deferred_signals():
    from numba.core import cgutils, types
    from numba.core.lowering import Lower
    from numba.np import arrayobj

__all__ = ["install", "uninstall"]


def _index_types(idxty: Any) -> tuple[Any, ...]:
    """The type of each index of ``a[idx]``: a tuple's members, or the one index."""
    if isinstance(idxty, types.BaseTuple):
        return tuple(idxty.types)  # type: ignore[attr-defined]  # Tuple's and UniTuple's
    return (idxty,)


def _one_element(context: Any, aryty: Any, idxty: Any) -> bool:
    """The access is to one element of a C-contiguous array, one integer per dimension
    (else it is left to numba)."""
    # numba's own array type only: a subclass (an array inside a record, a numpy
    # subclass) may have another data model
    if type(aryty) is not types.Array or aryty.layout != "C" or aryty.ndim == 0:
        return False
    if context.enable_boundscheck:
        return False
    index_types = _index_types(idxty)
    return len(index_types) == aryty.ndim and all(isinstance(t, types.Integer) for t in index_types)


def _element_pointer(
    context: Any, builder: Any, aryty: Any, ary: Any, idxty: Any, index: Any
) -> Any:
    """The address of ``ary[index]``, computed as numba's ``basic_indexing`` does."""
    index_types = _index_types(idxty)
    if isinstance(idxty, types.BaseTuple):
        indices = cgutils.unpack_tuple(builder, index, len(index_types))
    else:
        indices = [index]
    model = context.data_model_manager[aryty]
    data = builder.extract_value(ary, model.get_field_position("data"))
    shape_at = model.get_field_position("shape")
    dims: dict[int, Any] = {}

    def dim(ax: int) -> Any:
        if ax not in dims:
            dims[ax] = builder.extract_value(ary, [shape_at, ax])
        return dims[ax]

    offset = None
    for ax, (t, i) in enumerate(zip(index_types, indices, strict=True)):
        if t.signed:
            i = context.cast(builder, i, t, types.intp)
            known = getattr(i, "constant", None)  # an LLVM constant's value, when it is one
            if not (isinstance(known, int) and known >= 0):
                i = builder.select(
                    builder.icmp_signed("<", i, i.type(0)), builder.add(dim(ax), i), i
                )
        else:
            i = context.cast(builder, i, t, types.uintp)
        for later in range(ax + 1, aryty.ndim):  # row-major: times the later dimensions
            i = builder.mul(i, dim(later))
        offset = i if offset is None else builder.add(offset, i)
    return builder.gep(data, [offset])


def _lean_getitem(lower_getitem: Any) -> Any:
    def lower_getitem_lean(
        self: Any, resty: Any, expr: Any, value: Any, index: Any, signature: Any
    ) -> Any:
        if codegen.inside():
            aryty, idxty = signature.args
            if _one_element(self.context, aryty, idxty) and signature.return_type == aryty.dtype:
                ary = self.context.cast(
                    self.builder, self.loadvar(value.name), self.typeof(value.name), aryty
                )
                at = self.context.cast(
                    self.builder, self.loadvar(index.name), self.typeof(index.name), idxty
                )
                ptr = _element_pointer(self.context, self.builder, aryty, ary, idxty, at)
                item = arrayobj.load_item(self.context, self.builder, aryty, ptr)
                return self.context.cast(self.builder, item, signature.return_type, resty)
        return lower_getitem(self, resty, expr, value, index, signature)

    lower_getitem_lean.__wrapped__ = lower_getitem  # type: ignore[attr-defined]
    return lower_getitem_lean


def _lean_setitem(lower_setitem: Any) -> Any:
    def lower_setitem_lean(
        self: Any, target_var: Any, index_var: Any, value_var: Any, signature: Any
    ) -> Any:
        if codegen.inside():
            aryty, idxty, valty = signature.args
            targetty = self.typeof(target_var.name)
            if (
                _one_element(self.context, aryty, idxty)
                and types.unliteral(targetty) == types.unliteral(aryty)
                and isinstance(valty, types.Number | types.Boolean)
            ):
                at = self.context.cast(
                    self.builder, self.loadvar(index_var.name), self.typeof(index_var.name), idxty
                )
                val = self.context.cast(
                    self.builder, self.loadvar(value_var.name), self.typeof(value_var.name), valty
                )
                val = self.context.cast(self.builder, val, valty, aryty.dtype)
                ary = self.loadvar(target_var.name)
                ptr = _element_pointer(self.context, self.builder, aryty, ary, idxty, at)
                arrayobj.store_item(self.context, self.builder, aryty, val, ptr)
                return None
        return lower_setitem(self, target_var, index_var, value_var, signature)

    lower_setitem_lean.__wrapped__ = lower_setitem  # type: ignore[attr-defined]
    return lower_setitem_lean


def install() -> bool:
    """Install the lean accesses once a process; False where this numba lacks the methods."""
    if not all(hasattr(Lower, name) for name in ("lower_getitem", "lower_setitem")):
        return False
    if not all(hasattr(arrayobj, name) for name in ("load_item", "store_item")):
        return False
    codegen.wrap_once(Lower, "lower_getitem", _lean_getitem)
    codegen.wrap_once(Lower, "lower_setitem", _lean_setitem)
    return True


def uninstall() -> None:
    """numba's own lowering back (for benchmarks that compare against it)."""
    codegen.unwrap(Lower, "lower_getitem")
    codegen.unwrap(Lower, "lower_setitem")


INSTALLED = install()
