"""numba's typing of a builtin call, remembered while fdi compiles a kernel.

numba types a call to one of its builtins (``a[i]``, ``a[i] = x``, ``math.sqrt``) by
trying the builtin's templates in order until one matches, and does it again for each pass
of type inference and once more while lowering. ``getitem`` on an array has some twenty
``@overload`` templates ahead of the one that matches, and each failing one looks up its
own cache under the compile flags, which numba hashes and compares option by option. In
the paper's first compile that was 13,747 resolutions for 297 distinct calls (measured
here, docs/engine.md "The first compile").

``remembered`` keeps each resolved signature by the function, the typing context, the
compile flags (numba's own ``summary``), the argument types and keywords, and gives it
back the next time, with the implementation key numba's resolution records for lowering.
Only successes are kept: a failing call is typed again and fails as numba would. It acts
only inside fdi's compiles (``fdi.core.codegen.compiling``), and only for numba's
``Function`` types (not dispatchers, bound methods or external functions).
"""

from __future__ import annotations

from typing import Any

from . import codegen
from .signals import deferred_signals

with deferred_signals():
    from numba.core import targetconfig
    from numba.core.types import functions

__all__ = ["install", "uninstall"]

# key -> (the function, the context, its signature, its implementation key): the function
# and context are kept, and checked, as the key holds only their ids (numba's types are
# not all hashable cheaply, and an id is reused once its object is gone)
_seen: dict[tuple[Any, ...], tuple[Any, Any, Any, Any]] = {}


def impl_keys(function: Any) -> dict[Any, Any]:
    """The implementation key of each signature a numba ``Function`` resolved."""
    keys: dict[Any, Any] = function._impl_keys
    return keys


def remembered(get_call_type: Any) -> Any:
    def get_call_type_remembered(self: Any, context: Any, args: Any, kws: Any) -> Any:
        if type(self) is not functions.Function or not codegen.inside():
            return get_call_type(self, context, args, kws)
        flags = targetconfig.ConfigStack.top_or_none()
        key = (
            id(self),
            id(context),
            None if flags is None else flags.summary(),
            tuple(args),
            tuple(kws.items()),
        )
        try:
            hit = _seen.get(key)
        except TypeError:  # an unhashable argument type: typed as numba types it
            return get_call_type(self, context, args, kws)
        if hit is not None and hit[0] is self and hit[1] is context:
            _, _, sig, impl = hit
            # what numba's own resolution leaves behind for lowering (the same function
            # may have typed other arguments to the same signature since)
            impl_keys(self)[sig.args] = impl
            return sig
        sig = get_call_type(self, context, args, kws)
        _seen[key] = (self, context, sig, impl_keys(self)[sig.args])
        return sig

    get_call_type_remembered.__wrapped__ = get_call_type  # type: ignore[attr-defined]
    return get_call_type_remembered


def install() -> bool:
    """Install ``remembered`` once a process; False where this numba lacks the method."""
    if not hasattr(functions.BaseFunction, "get_call_type"):
        return False
    codegen.wrap_once(functions.BaseFunction, "get_call_type", remembered)
    return True


def uninstall() -> None:
    """numba's own typing back (for benchmarks that compare against it)."""
    codegen.unwrap(functions.BaseFunction, "get_call_type")
    _seen.clear()


INSTALLED = install()
