"""fdi's changes to numba's code generation, acting only while fdi compiles a kernel.

numba compiles every function into a library of its own: it optimises the library's
module, makes its machine code, and links the module into each caller, which optimises
and compiles it again. For fdi's kernels, which pass records of hundreds of arrays, that
is slow twice over (docs/engine.md, "Why the kernels look the way they do"):

- The kernels a kernel links in are ``linkonce_odr``, definitions another module may
  replace, so LLVM must keep their signatures whole, every leaf of every record, and
  inlines a callee called once only when it is small. Here they become internal
  (``_internal_callees``).
- An inner kernel, one compiled to be called from other kernels only (``inner=True``
  in ``compiling``), is neither optimised on its own nor made into machine code: no one
  runs that code, and its callers optimise and compile its module with theirs
  (``_machine_code_on_demand`` and what goes with it).
- LLVM neither vectorises nor unrolls fdi's loops (``_loops_as_written``): they run over
  2 to 7 joints and 1 to 6 task axes, counts known only when the loop runs, and the copies
  of each loop those passes make cost compile time the step did not win back.
- Each function's own passes, which tidy a kernel's module before its callers link it in,
  run at -O1 (``_functions_lightly``): the module passes over the whole run, at numba's
  -O3, optimise every kernel again once it is inlined.

Each is a wrapper of a private method of numba's (checked on the pinned versions),
installed once a process; where this numba lacks one, nothing is installed and only the
speed is lost. Other numba code in the process is left alone: the wrappers act only
inside ``compiling``, which fdi's dispatchers enter (``fdi.core.jit``).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .signals import deferred_signals

with deferred_signals():
    from numba.core import codegen as numba_codegen
    from numba.core.codegen import CPUCodegen, CPUCodeLibrary, JITCodeLibrary, JITCPUCodegen
    from numba.core.llvm_bindings import llvm  # llvmlite's binding, as numba holds it

__all__ = ["compiling", "inside", "unwrap", "wrap_once"]

_state = threading.local()  # .stack: whether each fdi compile on this thread is inner


def _stack() -> list[bool]:
    stack: list[bool] | None = getattr(_state, "stack", None)
    if stack is None:
        stack = _state.stack = []
    return stack


def inside() -> bool:
    """This thread is compiling one of fdi's kernels."""
    return bool(_stack())


@contextmanager
def compiling(*, inner: bool) -> Iterator[None]:
    """The block compiles one of fdi's kernels: an inner one (no Python entry) or not."""
    stack = _stack()
    stack.append(inner)
    try:
        yield
    finally:
        stack.pop()


def _internal_callees(optimize: Any) -> Any:
    """numba's optimisation of a library's final module, which, inside fdi's compiles,
    first gives the kernels it linked in internal linkage, and skips an inner kernel's.

    Internal, LLVM drops the arguments a callee does not read (some 1,500 words a call
    for the control step) and inlines the kernels called once: the paper arm's step went
    from 11.3 to 4.7 us, the compile unchanged. The kernels' own functions stay external,
    for numba to call and to link elsewhere.
    """

    def optimize_final_module(self: Any) -> None:
        stack = _stack()
        if stack:
            for fn in self._final_module.functions:
                if not fn.is_declaration and fn.linkage.name == "linkonce_odr":
                    fn.linkage = "internal"
            if stack[-1]:
                return
        optimize(self)

    optimize_final_module.__wrapped__ = optimize  # type: ignore[attr-defined]
    return optimize_final_module


def _machine_code_on_demand(finalize: Any) -> Any:
    """numba's finalisation of a library, which makes its machine code at once, except
    inside an inner kernel's compile: there the machine code waits until a function the
    library defines is asked for (``_pointer_on_demand``), which for an inner kernel is
    never (it has no Python entry), while its callers link in its module."""

    def finalize_final_module(self: Any) -> None:
        stack = _stack()
        if stack and stack[-1]:
            # what numba's finalisation checks before it hands the module to LLVM
            self._finalize_dynamic_globals()
            self._verify_declare_only_symbols()
            self._finalized = True
            self._fdi_pending = finalize
            return
        finalize(self)

    finalize_final_module.__wrapped__ = finalize  # type: ignore[attr-defined]
    return finalize_final_module


def _pointer_on_demand(pointer: Any) -> Any:
    def get_pointer_to_function(self: Any, name: str) -> int:
        finalize = getattr(self, "_fdi_pending", None)
        if finalize is not None:
            functions = self._final_module.functions
            if not any(f.name == name and not f.is_declaration for f in functions):
                return 0  # numba's answer for a function the library does not define
            self._fdi_pending = None
            finalize(self)
        address: int = pointer(self, name)
        return address

    get_pointer_to_function.__wrapped__ = pointer  # type: ignore[attr-defined]
    return get_pointer_to_function


def _bitcode_when_pending(serialize: Any) -> Any:
    def serialize_using_object_code(self: Any) -> Any:
        # no machine code to cache: the module, which numba's cache loads as well
        if getattr(self, "_fdi_pending", None) is not None:
            return self.serialize_using_bitcode()
        return serialize(self)

    serialize_using_object_code.__wrapped__ = serialize  # type: ignore[attr-defined]
    return serialize_using_object_code


def _env_when_placed(set_env: Any) -> Any:
    def set_env_placed(self: Any, env_name: str, env: Any) -> None:
        # an inner kernel's environment pointer has no address without its machine code
        # (numba would write through a null pointer); fdi's kernels never read it
        if self._engine.get_global_value_address(env_name):
            set_env(self, env_name, env)

    set_env_placed.__wrapped__ = set_env  # type: ignore[attr-defined]
    return set_env_placed


def _loops_as_written(create_pass_builder: Any) -> Any:
    """numba's LLVM pass builder, which inside fdi's compiles leaves loops unvectorised and
    unrolled only where a loop asks for it.

    Measured here, side by side on the paper's fault run (docs/engine.md, "The first
    compile"): with numba's loop vectorisation and unrolling, the loop's module passes and
    machine code took 12.9 and 4.5 s of LLVM's timers; without them, and with
    ``fdi.core.record_values``, 10.6 and 2.5 s, the step no slower on the paper's arm,
    Panda and UR5, and the results the same bit for bit (no ``fastmath``: no pass may
    reorder arithmetic, so neither pass changes a result).
    """

    def create_pass_builder_for_fdi(
        tm: Any, opt: int = 2, loop_vectorize: bool = False, slp_vectorize: bool = False
    ) -> Any:
        if not _stack():
            return create_pass_builder(tm, opt, loop_vectorize, slp_vectorize)
        pto = llvm.create_pipeline_tuning_options()
        pto.speed_level = int(opt)
        pto.slp_vectorization = False
        pto.loop_vectorization = False
        pto.loop_unrolling = False
        return llvm.create_pass_builder(tm, pto)

    create_pass_builder_for_fdi.__wrapped__ = create_pass_builder  # type: ignore[attr-defined]
    return create_pass_builder_for_fdi


def _functions_lightly(function_pass_manager: Any) -> Any:
    """numba's pass manager for each function of a new module, which inside fdi's compiles
    runs LLVM's function simplification at -O1 rather than -O3.

    Those passes tidy each kernel's module before its callers link it in; the module passes
    over the whole run, at -O3, optimise every kernel again, inlined. Measured here, four
    cold compiles of the paper's fault run each way, one after the other (docs/engine.md,
    "The first compile"): 24.0 against 25.8 s of CPU (medians), the step no slower on the
    paper's arm, Panda and UR5, and the results the same bit for bit.
    """

    def function_pass_manager_for_fdi(self: Any, *args: Any, **kwargs: Any) -> Any:
        if _stack():
            kwargs.setdefault("opt", 1)
        return function_pass_manager(self, *args, **kwargs)

    function_pass_manager_for_fdi.__wrapped__ = function_pass_manager  # type: ignore[attr-defined]
    return function_pass_manager_for_fdi


_WRAPPERS = [
    (CPUCodeLibrary, "_optimize_final_module", _internal_callees),
    (CPUCodeLibrary, "_finalize_final_module", _machine_code_on_demand),
    (JITCodeLibrary, "get_pointer_to_function", _pointer_on_demand),
    (CPUCodeLibrary, "serialize_using_object_code", _bitcode_when_pending),
    (JITCPUCodegen, "set_env", _env_when_placed),
    (numba_codegen, "create_pass_builder", _loops_as_written),
    (CPUCodegen, "_function_pass_manager", _functions_lightly),
]
# what the wrappers call besides the methods they wrap
_USED = [
    (CPUCodeLibrary, "_finalize_dynamic_globals"),
    (CPUCodeLibrary, "_verify_declare_only_symbols"),
    (CPUCodeLibrary, "serialize_using_bitcode"),
]


def wrap_once(owner: Any, name: str, wrap: Any) -> Any:
    """``owner.name`` (a numba class's method, or a module's function) replaced by
    ``wrap(it)``, unless a wrapper is in already; the original, numba's own."""
    function = getattr(owner, name)
    original = getattr(function, "__wrapped__", None)
    if original is None:
        original = function
        setattr(owner, name, wrap(function))
    return original


def unwrap(owner: Any, name: str) -> None:
    """numba's own ``owner.name`` back, where ``wrap_once`` replaced it."""
    original = getattr(getattr(owner, name), "__wrapped__", None)
    if original is not None:
        setattr(owner, name, original)


def install() -> dict[str, Any]:
    """Install the wrappers once a process; numba's functions they wrap, by name."""
    if not all(hasattr(cls, name) for cls, name, _ in _WRAPPERS) or not all(
        hasattr(cls, name) for cls, name in _USED
    ):
        return {}
    return {name: wrap_once(cls, name, wrap) for cls, name, wrap in _WRAPPERS}


def uninstall() -> None:
    """numba's own functions back (for benchmarks that compare against them)."""
    for cls, name, _ in _WRAPPERS:
        unwrap(cls, name)


NUMBAS = install()
