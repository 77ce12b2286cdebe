"""Records kept as values, not in stack slots, while numba lowers one of fdi's kernels.

numba's lowering gives a variable a stack slot unless it is assigned once and used only in
the block that assigns it. Each use of the variable then loads its whole value from the
slot, and each ``del`` that numba inserts stores zeros over it. For a record (a NamedTuple
of arrays, or a tuple) the value is a structure of some seven words per array: the loop's
run is 342 arrays, about 2,400 words. LLVM's SROA pass must split each of those loads and
stores into their words before it can see that they are all the same value: 2.1 of the
5.0 s of LLVM's passes over the loop's own function, measured here (docs/engine.md, "The
first compile").

Inside fdi's compiles (``fdi.core.codegen.inside``), a record variable is kept as the
LLVM value itself, with no slot, when it is assigned once, in a block that dominates every
block that uses or deletes it and that numba lowers before them (in label order), and it
is not read in its own block before the assignment. That is numba's own rule for a
variable used in one block, widened to the blocks its assignment dominates: there the
value is always defined. A function's record arguments, assigned in its first block, are
the common case. Other variables, and numba's compiles of other code, are left to numba.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from typing import Any

from . import codegen
from .signals import deferred_signals

with deferred_signals():
    from numba.core import ir, types
    from numba.core.analysis import compute_cfg_from_blocks, compute_use_defs, must_use_alloca
    from numba.core.lowering import Lower

__all__ = ["install", "kept_values", "uninstall"]


def kept_values(blocks: dict[int, Any], is_record: Callable[[str], bool]) -> set[str]:
    """The record variables of numba IR ``blocks`` (label -> ``ir.Block``) that can be
    kept as values: assigned once, in a block that dominates and precedes every block that
    uses or deletes them, and not read there before the assignment."""
    defined: dict[str, list[int]] = defaultdict(list)
    touched: dict[str, set[int]] = defaultdict(set)  # blocks that use or delete it
    for label, block in blocks.items():
        for stmt in block.body:
            if isinstance(stmt, ir.Assign):
                defined[stmt.target.name].append(label)
            elif isinstance(stmt, ir.Del):
                touched[stmt.value].add(label)
    read_first = compute_use_defs(blocks).usemap  # label -> read before assigned there
    for label, names in read_first.items():
        for name in names:
            touched[name].add(label)
    dominators = compute_cfg_from_blocks(blocks).dominators()
    in_slots = must_use_alloca(blocks)
    kept = set()
    for name, labels in defined.items():
        if len(labels) != 1 or name in in_slots or not is_record(name):
            continue
        home = labels[0]
        if name in read_first[home]:
            continue
        others = touched[name] - {home}
        if all(label > home and home in dominators.get(label, ()) for label in others):
            kept.add(name)
    return kept


def _with_records_kept(find: Any) -> Any:
    def find_singly_assigned_variable(self: Any) -> None:
        find(self)
        if not codegen.inside() or self.func_ir.func_id.is_generator:
            return

        def is_record(name: str) -> bool:
            return isinstance(self.typeof(name), types.BaseTuple)

        self._singly_assigned_vars |= kept_values(self.func_ir.blocks, is_record)

    find_singly_assigned_variable.__wrapped__ = find  # type: ignore[attr-defined]
    return find_singly_assigned_variable


def install() -> bool:
    """Install the wider rule once a process; False where this numba lacks the method."""
    if not hasattr(Lower, "_find_singly_assigned_variable"):
        return False
    codegen.wrap_once(Lower, "_find_singly_assigned_variable", _with_records_kept)
    return True


def uninstall() -> None:
    """numba's own rule back (for benchmarks that compare against it)."""
    codegen.unwrap(Lower, "_find_singly_assigned_variable")


INSTALLED = install()
