"""The decorators of fdi's compiled kernels.

``kernel`` compiles with numba, caches the machine code (in CACHE_DIR, keyed by the
sources' content, so later processes load it in seconds instead of compiling for a
minute or more, wherever the package sits), releases the GIL, and switches off numba's
reference counting. The kernels allocate nothing and write into arrays their callers
own, so they need no reference counting; with it, every read of an array inside a record
costs an atomic increment and decrement, which cost more than the arithmetic (3.1
against 1.7 us for the paper arm's model terms, measured here). Batches run the one
compiled loop on Python threads (``fdi.sim.batch``), so there is no second, parallel
loop to compile. A kernel called from another kernel is compiled there as its inner
twin, without a Python entry, and whole (once more) only where Python calls it;
``subkernel`` makes only the twin, for a kernel only kernels call (docs/engine.md, "The
first compile"). While fdi compiles, numba's code generation is changed
(``fdi.core.codegen``), its typing of builtin calls is remembered
(``fdi.core.call_types``), its lowering keeps records as values
(``fdi.core.record_values``) and reads and writes one element of an array straight from
the array's value (``fdi.core.array_access``); a kernel called from another kernel is
compiled once for its arguments' plain types, not once per constant they pass.
"""

from __future__ import annotations

import hashlib
import logging
import os
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from . import array_access, call_types, codegen, record_values  # noqa: F401  (installed)
from .errors import FdiError
from .signals import deferred_signals

# numba's C extensions print an interrupted import's error to stderr themselves
# (PyErr_Print), before fdi's handler can make it one line: a signal waits for the import
with deferred_signals():
    import numba
    from numba.core import errors as numba_errors
    from numba.core import types
    from numba.core.caching import (
        CompileResultCacheImpl,
        FunctionCache,
        _CacheLocator,
        _SourceFileBackedLocatorMixin,
    )
    from numba.core.registry import CPUDispatcher

__all__ = [
    "CACHE_DIR",
    "as_array",
    "compile_notice",
    "entry_point",
    "kernel",
    "source_digest",
    "subkernel",
]

log = logging.getLogger("fdi")
# what a first compile cost on this project's 2-core machine, cold cache: the paper's
# run's loop 18-25 s, one live loop's call (a Diagnoser's, a controller's) 3-11 s
COMPILE_ESTIMATE = "about half a minute of CPU"
ENTRY_ESTIMATE = "about ten seconds of CPU"


PACKAGE = Path(__file__).resolve().parents[1]  # the fdi package: core/ is one level down


def source_digest(package: Path = PACKAGE) -> str:
    """A hash of every module of the package, in every subpackage, by path and content.

    numba invalidates a cached function only when its own file changes, but a kernel
    inlines kernels of other modules (and of other subpackages); keying the cache folder by
    this hash makes any change to any module recompile everything.
    """
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> str:
    """Where compiled kernels are cached: a folder per version of fdi's sources
    (``source_digest``). The base is $FDI_CACHE_DIR, else $XDG_CACHE_HOME/fdi/numba
    (~/.cache/fdi/numba); delete it to reclaim the space.
    """
    base = os.environ.get("FDI_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(xdg, "fdi", "numba")
    return os.path.join(base, source_digest())


CACHE_DIR = _cache_dir()


class _PackageLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """Where numba caches a kernel: under CACHE_DIR by its module's folder inside fdi.

    numba's own locator names the folder by a hash of the module's absolute path, so the
    same sources at another path (a clone's tests beside an installed wheel, a moved
    virtual environment) compiled everything again. CACHE_DIR is already keyed by the
    sources' content (``source_digest``), and numba checks each module's content itself.
    """

    def __init__(self, py_func: Any, py_file: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        inside = Path(py_file).resolve().parent.relative_to(PACKAGE)
        self._cache_path = os.path.join(CACHE_DIR, "kernels", *inside.parts)

    def get_cache_path(self) -> str:
        return self._cache_path

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> _PackageLocator | None:
        if not Path(py_file).resolve().is_relative_to(PACKAGE):
            return None  # not fdi's: numba's own locators
        located: _PackageLocator | None = super().from_function(py_func, py_file)
        return located


class _CacheImpl(CompileResultCacheImpl):
    # numba's own class attribute, overridden: fdi's locator first, then numba's
    _locator_classes = [_PackageLocator, *CompileResultCacheImpl._locator_classes]  # noqa: RUF012


class _Cache(FunctionCache):
    _impl_class = _CacheImpl


class _InnerCacheImpl(_CacheImpl):
    def get_filename_base(self, fullname: str, abiflags: str) -> str:
        # a kernel's inner twin has the same function and signatures as the kernel, but no
        # Python entry: a file of its own, so that neither loads the other's machine code
        base: str = super().get_filename_base(fullname, abiflags)
        return base + "-inner"


class _InnerCache(FunctionCache):
    _impl_class = _InnerCacheImpl


# _nrt is numba's private switch of its reference counting (checked on the pinned versions).
# No C-callback wrapper: nothing takes a kernel's address, and the wrapper of a function
# of records is as large as the function.
_OPTIONS: dict[str, Any] = {"nogil": True, "_nrt": False, "no_cfunc_wrapper": True}


def _cached(dispatcher: Any) -> Any:
    """``dispatcher`` with its machine code cached by ``_PackageLocator`` (what numba's
    ``enable_caching`` does, with fdi's locator)."""
    cache = _InnerCache if isinstance(dispatcher, _KernelOnly) else _Cache
    dispatcher._cache = cache(dispatcher.py_func)
    return dispatcher


class _Kernel(CPUDispatcher):
    """A kernel's dispatcher, whose compiles are fdi's (``codegen.compiling``).

    Called from Python, it is this dispatcher; called from another kernel, it is its
    ``_inner`` twin (``_KernelOnly``), which numba finds through the type it gives the
    kernel. So a kernel that only other kernels call in a run gets no Python entry, no
    optimisation of its own and no machine code of its own: its callers optimise and
    compile it with everything else they link in. That cut the paper's first compile
    from 88 to 66 s of CPU, the step unchanged (docs/engine.md, "The first compile").
    """

    _inner: _KernelOnly | None = None

    @property
    def _numba_type_(self) -> Any:
        return types.Dispatcher(self if self._inner is None else self._inner)

    def compile(self, sig: Any) -> Any:
        with codegen.compiling(inner=isinstance(self, _KernelOnly)):
            return super().compile(sig)

    def get_call_template(self, args: Any, kws: Any) -> Any:
        """numba's call template for a call from another kernel, compiled for the
        arguments' plain types.

        numba compiles a callee once for each constant it is called with (an index, a
        module constant, a literal bool): the paper's run compiled ``motion_inv`` four
        times, ``_inertia_times`` and ``_mark`` three times, ``rnea`` and ``frame`` twice.
        Compiled once for the plain types, the calls convert their constants; the callees
        are inlined, and LLVM propagates the constants there (docs/engine.md, "The first
        compile"). A callee that types only with a constant (a tuple of mixed types
        indexed by it) is compiled for the constant, as numba would.
        """
        plain = tuple(types.unliteral(a) for a in args)
        plain_kws = {k: types.unliteral(v) for k, v in kws.items()}
        if plain == tuple(args) and plain_kws == dict(kws):
            return super().get_call_template(args, kws)
        try:
            return super().get_call_template(plain, plain_kws)
        except numba_errors.TypingError:
            return super().get_call_template(args, kws)


def kernel(func: Any) -> Any:
    """Compile ``func`` with numba, cached, without the GIL or reference counting: with a
    Python entry where Python calls it, and without one (``_Kernel._inner``) where other
    kernels do."""
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # set by numba at run time
        return func
    outer = _cached(_Kernel(py_func=func, locals={}, targetoptions={"nopython": True, **_OPTIONS}))
    outer._inner = subkernel(func)
    return outer


class _KernelOnly(_Kernel):
    """A kernel without a Python entry: numba calls it from other kernels only.

    Its CPython wrapper would unbox every array of its record arguments, and compiling
    those wrappers (and their machine code) was a large share of the first compile
    (docs/engine.md, "The first compile"). Calling it from Python would jump into code
    that expects unboxed arguments, so that is refused here.
    """

    def __call__(self, *args: object, **kwargs: object) -> Any:
        f = self.py_func
        raise FdiError(
            f"{f.__module__}.{f.__qualname__} is compiled to be called from fdi's kernels "
            "only; call the Python function that wraps it, or its .py_func"
        )


def subkernel(func: Any) -> Any:
    """Compile ``func`` as ``kernel`` does, without its Python entry (``_KernelOnly``):
    for the kernels that only other kernels call."""
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # set by numba at run time
        return func
    return _cached(
        _KernelOnly(
            py_func=func,
            locals={},
            targetoptions={"nopython": True, "no_cpython_wrapper": True, **_OPTIONS},
        )
    )


def as_array(a: object, dtype: type = float) -> np.ndarray:
    """``a`` as a C-contiguous, writable array: the one array type the kernels are built for.

    Config arrays are read-only, and numba compiles a second version of every kernel for
    read-only arrays; a copy is made only when the array is not already of the right kind.
    """
    x: np.ndarray = np.ascontiguousarray(a, dtype=dtype)
    return x if x.flags.writeable else x.copy()


def entry_point(dispatcher: Any, *args: object, estimate: str = ENTRY_ESTIMATE) -> Any:
    """The compiled function for the types of ``args``, to call without numba's dispatch.

    On every call, numba's dispatcher types each argument to pick the compiled version; for
    records (NamedTuples of a few dozen arrays) that costs far more than the maths: the
    observer's step took 12.5 us through the dispatcher against 1.3 us through its entry
    point (the paper's arm, measured here). The entry point unboxes its arguments without
    checking their types, so the caller must pass exactly the types of ``args`` every time
    (``as_array`` arrays, Python floats and bools). Without numba compilation (the
    NUMBA_DISABLE_JIT debugging switch) this is the Python function itself. A first call
    that compiles says so (``compile_notice``, with ``estimate``: one live loop's call by
    default, ``COMPILE_ESTIMATE`` for a whole run's loop).
    """
    overloads = getattr(dispatcher, "overloads", None)
    if overloads is None:
        return dispatcher
    sig = tuple(numba.typeof(a) for a in args)
    if sig not in overloads:
        with compile_notice(estimate=estimate):
            dispatcher.compile(sig)
    return overloads[sig].entry_point


@contextmanager
def compile_notice(after: float = 2.0, estimate: str = COMPILE_ESTIMATE) -> Iterator[None]:
    """Say so when the block, a kernel's first call, compiles rather than loads the cache.

    Loading takes a second or two, compiling several seconds or more; so a block still
    running after ``after`` seconds is compiling: one line on the "fdi" log then (what,
    once, about how long: ``estimate``), the elapsed seconds on a terminal's stderr while it
    goes on, and one line with the time it took. A block that ends sooner says nothing.
    """
    done = threading.Event()
    start = time.perf_counter()
    said = threading.Event()

    def watch() -> None:
        if done.wait(after):
            return
        said.set()
        log.warning(
            "fdi: compiling the engine for this machine, once per version of fdi and kind "
            "of run (%s; later runs load it in seconds) ...",
            estimate,
        )
        tty = sys.stderr.isatty()
        while not done.wait(1.0):
            if tty:
                sys.stderr.write(f"\r  compiling: {time.perf_counter() - start:.0f} s")
                sys.stderr.flush()
        if tty:
            sys.stderr.write("\r\033[K")

    watcher = threading.Thread(target=watch, name="fdi-compile-notice", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()
        if said.is_set():
            log.warning("fdi: compiled in %.0f s", time.perf_counter() - start)
