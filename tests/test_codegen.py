"""fdi's changes to numba's lowering and LLVM passes, which act only inside fdi's compiles:
records kept as values (fdi.core.record_values) and loops neither vectorised nor unrolled
(fdi.core.codegen)."""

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
