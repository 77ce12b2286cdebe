"""fdi's changes to numba's lowering and LLVM passes, which act only inside fdi's compiles:
records kept as values (fdi.core.record_values), one element of an array read and written
straight from its value (fdi.core.array_access), loops neither vectorised nor unrolled and
each function's own passes at -O1 (fdi.core.codegen)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

_RECORDS = """
from typing import NamedTuple

import numba
import numpy as np

from fdi.core.jit import kernel


class Pair(NamedTuple):
    a: np.ndarray
    b: np.ndarray


def dot(r, n):
    s = 0.0
    for i in range(n):
        s += r.a[i] * r.b[i]
    return s


dot_fdi = kernel(dot)
dot_numba = numba.njit(dot)
"""


def _frontend(fn):
    from numba.core.compiler import run_frontend

    return run_frontend(fn).blocks


def _records(*names):
    return lambda name: name in names


def test_a_record_is_kept_as_a_value_where_its_assignment_dominates_every_use():
    from fdi.core.record_values import kept_values

    def argument_in_a_loop(r, n):
        s = 0.0
        for i in range(n):
            s += r[i]
        return s

    def before_the_loop(r, n):
        z = r
        s = 0.0
        for i in range(n):
            s += z[i]
        return s

    def in_two_branches(r, u, c):
        if c:
            x = r
        else:
            x = u
        return x[0]

    def in_the_loop_used_after(r, n):
        y = r
        for _ in range(n):
            y = r
        return y[0]

    def only_in_the_loop_used_after(r, n):
        for _ in range(n):
            w = r
        return w[0]

    assert kept_values(_frontend(argument_in_a_loop), _records("r")) == {"r"}
    assert kept_values(_frontend(before_the_loop), _records("r", "z")) == {"r", "z"}
    assert kept_values(_frontend(in_two_branches), _records("x")) == set()
    assert kept_values(_frontend(in_the_loop_used_after), _records("y")) == set()
    # assigned once, but in a block the use after the loop need not pass through
    assert kept_values(_frontend(only_in_the_loop_used_after), _records("w")) == set()
    # not a record: left to numba
    assert kept_values(_frontend(argument_in_a_loop), _records()) == set()


def test_records_are_kept_as_values_inside_fdis_compiles_only(tmp_path, monkeypatch):
    from numba.core.lowering import Lower

    from fdi.core import codegen

    wider = Lower._find_singly_assigned_variable
    kept: dict[bool, set[str]] = {}

    def spy(self):
        wider(self)
        if self.fndesc.qualname == "dot":
            kept[codegen.inside()] = set(self._singly_assigned_vars)

    monkeypatch.setattr(Lower, "_find_singly_assigned_variable", spy)
    (tmp_path / "records.py").write_text(_RECORDS)
    spec = importlib.util.spec_from_file_location("records", tmp_path / "records.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.Pair(np.array([1.5, -0.25, 4.0]), np.array([2.0, 8.0, 0.5]))
    assert mod.dot_fdi(r, 3) == mod.dot_numba(r, 3) == 1.5 * 2.0 - 0.25 * 8.0 + 4.0 * 0.5
    assert "r" in kept[True]  # the record argument, used in the loop: no stack slot
    assert "r" not in kept[False]  # numba's own rule: used outside its block, a slot


_ELEMENTS = """
import numba
import numpy as np

from fdi.core.jit import kernel

LAST = -1


def access(v, m, c, n, out, i, j, u, small, flag):
    out[0] = v[i] + v[LAST] + v[-2] + v[0]  # a variable, module and literal constants
    out[1] = m[i, j] + m[-1, -1] + m[j, i]
    out[2] = c[1, j, i] + c[-1, 0, -1]
    out[3] = v[u] + m[u, np.uint64(1)]  # unsigned indices: no wrap
    out[4] = v[small] + m[small, -small]  # int32 indices, one negative
    t = (i, j)
    out[5] = m[t]  # a tuple index
    v[i] = 7  # an int stored into a float array, as numba casts it
    v[-1] += 0.5
    m[j, -1] = flag  # a bool stored
    c[j, -1, i] *= -2.0
    out[6] = v[i] + v[-1] + m[j, -1] + c[j, -1, i]
    n[-1] = 9.75  # truncated, as numba stores a float into an int array
    out[7] = n[2] + n[np.uint64(2)]
    out[8] = c[0][1, 1]  # a view, then its element: the view left to numba
    out[9] = v[1:3].sum()  # a slice: numba's


access_fdi = kernel(access)
access_numba = numba.njit(access)
"""


def test_one_element_is_read_and_written_as_numba_does_inside_fdis_compiles(tmp_path, monkeypatch):
    from fdi.core import array_access

    lean = []
    pointer = array_access._element_pointer

    def spy(context, builder, aryty, *args):
        lean.append(aryty.ndim)
        return pointer(context, builder, aryty, *args)

    monkeypatch.setattr(array_access, "_element_pointer", spy)
    (tmp_path / "elements.py").write_text(_ELEMENTS)
    spec = importlib.util.spec_from_file_location("elements", tmp_path / "elements.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(7)
    arrays = [
        rng.standard_normal(6),
        rng.standard_normal((4, 5)),
        rng.standard_normal((2, 3, 4)),
        np.zeros(3, dtype=np.int64),
        np.zeros(12),
    ]
    args = (2, 1, np.uint64(3), np.int32(1), True)
    ours, theirs = [a.copy() for a in arrays], [a.copy() for a in arrays]
    mod.access_fdi(*ours, *args)
    count = len(lean)
    mod.access_numba(*theirs, *args)
    got, want = ours[-1], theirs[-1]
    assert got.tobytes() == want.tobytes()  # the same to the bit, reads and writes
    assert all(a.tobytes() == b.tobytes() for a, b in zip(ours, theirs, strict=True))
    assert got[7] == 18.0  # n[-1] = 9 twice
    assert got[0] == arrays[0][2] + arrays[0][-1] + arrays[0][-2] + arrays[0][0]
    # the lean path took the element accesses of fdi's compile (1-, 2- and 3-dimensional,
    # the view's element included), and none of numba's own compile
    assert count > 0 and set(lean) == {1, 2, 3}
    assert len(lean) == count


@pytest.mark.parametrize("inside", [True, False])
def test_loops_are_neither_vectorised_nor_unrolled_inside_fdis_compiles_only(inside):
    import llvmlite.binding as llvm
    from numba.core import codegen as numba_codegen

    from fdi.core import codegen

    tm = llvm.Target.from_default_triple().create_target_machine()
    if inside:
        with codegen.compiling(inner=False):
            pb = numba_codegen.create_pass_builder(tm, opt=3, loop_vectorize=True)
    else:
        pb = numba_codegen.create_pass_builder(tm, opt=3, loop_vectorize=True)
    pto = pb._pto
    assert pto.speed_level == 3
    assert pto.loop_vectorization is not inside
    assert pto.loop_unrolling is not inside
    assert pto.slp_vectorization is False


@pytest.mark.parametrize("inside", [True, False])
def test_each_functions_own_passes_run_at_o1_inside_fdis_compiles_only(inside):
    from numba.core.registry import cpu_target

    from fdi.core import codegen

    numbas = cpu_target.target_context.codegen()
    if inside:
        with codegen.compiling(inner=True):
            _, pb = numbas._function_pass_manager()
    else:
        _, pb = numbas._function_pass_manager()
    assert pb._pto.speed_level == (1 if inside else 3)
    # the module passes over everything a kernel links in stay numba's -O3
    with codegen.compiling(inner=False):
        _, module_pb = numbas._module_pass_manager()
    assert module_pb._pto.speed_level == 3


_ADDRESS = """
from typing import NamedTuple

import numpy as np

from fdi.core.jit import kernel
from fdi.core.record_address import record_at


class Inner(NamedTuple):
    m: np.ndarray  # (2, 3) C
    f: np.ndarray  # (3, 2) Fortran order
    k: np.ndarray  # (2,) int64


class Outer(NamedTuple):
    a: np.ndarray  # (3,)
    scale: float
    count: int
    on: bool
    inner: Inner
    pair: tuple  # (2,) of float


@kernel
def digest(r):
    s = 0.0
    for i in range(r.a.shape[0]):
        s += (i + 1) * r.a[i]
    for i in range(r.inner.m.shape[0]):
        for j in range(r.inner.m.shape[1]):
            s += (10 * i + j + 1) * r.inner.m[i, j] + (i + 7 * j + 3) * r.inner.f[j, i]
    for i in range(r.inner.k.shape[0]):
        s += (i + 5) * r.inner.k[i]
    s += r.scale * r.count + (100.0 if r.on else 0.0) + r.pair[0] - 3.0 * r.pair[1]
    r.a[0] = s  # written in place, into the caller's array
    return s


@kernel
def digest_at(address, record_type):
    return digest(record_at(address, record_type))
"""


def test_a_record_passed_by_address_reads_and_writes_as_the_record_itself(tmp_path):
    from fdi.core.record_address import pack

    (tmp_path / "address.py").write_text(_ADDRESS)
    spec = importlib.util.spec_from_file_location("address", tmp_path / "address.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(7)

    def record():
        inner = mod.Inner(
            rng.normal(size=(2, 3)), np.asfortranarray(rng.normal(size=(3, 2))), np.array([4, -9])
        )
        return mod.Outer(rng.normal(size=3), 1.25, 3, True, inner, (0.5, -2.0))

    direct = record()
    by_address = direct._replace(a=direct.a.copy())
    expected = mod.digest(direct)  # numba's own unboxing of the record
    packed = pack(by_address)
    assert packed.buffer.nbytes > 0 and packed.record is by_address
    got = mod.digest_at(packed.address, packed.type)
    assert got == expected  # bit for bit: the same value read the other way
    assert by_address.a[0] == expected  # the kernel wrote into the caller's array
    assert np.array_equal(by_address.a[1:], direct.a[1:])


def test_a_record_member_that_cannot_be_passed_by_address_is_named():
    from typing import NamedTuple

    from fdi.core.errors import FdiError
    from fdi.core.record_address import pack

    class Odd(NamedTuple):
        a: np.ndarray
        ratio: np.float32

    with pytest.raises(FdiError) as e:
        pack(Odd(np.zeros(2), np.float32(0.5)))
    assert str(e.value) == (
        "record[1]: a float32 cannot be passed by address; expected arrays, 64-bit numbers, "
        "bools and records of them"
    )
