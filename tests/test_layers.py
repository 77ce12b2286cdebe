"""The structure: one vocabulary below everything, no import circle, records that behave."""

from __future__ import annotations

import ast
import pickle
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

import fdi

from .conftest import CONFIGS, ROOT

PACKAGE = ROOT / "fdi"


def _imports(path) -> set[str]:
    """The fdi modules a module imports, at any depth of its code (lazy imports too)."""
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                base = node.module or ""
                if base:
                    out.add(base.split(".")[0])
                else:
                    out.update(a.name for a in node.names)
            elif (node.module or "").startswith("fdi."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[1] for a in node.names if a.name.startswith("fdi."))
    return out


def test_no_import_circle_in_the_package():
    graph = {
        p.stem: _imports(p) & {q.stem for q in PACKAGE.glob("*.py")} for p in PACKAGE.glob("*.py")
    }
    graph.pop("__init__")
    for deps in graph.values():
        deps.discard("__init__")
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycle = [*path[path.index(dep) :], dep] if dep in path else [node, dep]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if dep not in state:
                visit(dep, [*path, dep])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def _runtime_imports(name: str) -> set[str]:
    tree = ast.parse((PACKAGE / f"{name}.py").read_text())
    return {
        n.module if isinstance(n, ast.ImportFrom) else n.names[0].name
        for n in tree.body  # module level: what runs at import (TYPE_CHECKING is an If)
        if isinstance(n, (ast.Import, ast.ImportFrom))
    }


def test_records_import_only_numpy():
    allowed = {"__future__", "dataclasses", "collections.abc", "typing", "numpy"}
    assert _runtime_imports("records") <= allowed | {"_record"}
    assert _runtime_imports("_record") <= allowed


@pytest.mark.parametrize("module", ["fdi.observer", "fdi.controller", "fdi.plant", "fdi.engine"])
def test_the_numerical_core_does_not_import_the_config_layer(module):
    # numba itself imports PyYAML (to read its own optional .numba_config.yaml), so what is
    # checked is that none of fdi's YAML-reading modules is loaded
    code = f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith('fdi')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = eval(out.stdout)
    for banned in ("fdi.config", "fdi.yamlio", "fdi.cli", "fdi.plots"):
        assert banned not in loaded, (module, loaded)


def test_records_compare_hash_and_stay_read_only_after_pickling():
    a = fdi.load_config(CONFIGS / "reyes_kelly.yaml")
    b = fdi.load_config(CONFIGS / "reyes_kelly.yaml")
    assert a == b and hash(a) == hash(b)
    assert len({a, b}) == 1
    c = replace(a, simulation=replace(a.simulation, seed=1))
    assert a != c
    d = replace(a.observer, Gamma=a.observer.Gamma * 2.0)
    assert d != a.observer
    back = pickle.loads(pickle.dumps(a))
    assert back == a and hash(back) == hash(a)
    for array in (back.observer.Lambda, back.simulation.q0, back.fault.value):
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    with pytest.raises(AttributeError):
        back.n = 3  # type: ignore[misc]


def test_negative_zero_hashes_like_zero():
    from fdi.faults import Bias

    assert Bias(0.0, np.array([0.0, -0.0])) == Bias(0.0, np.array([0.0, 0.0]))
    assert hash(Bias(0.0, np.array([0.0, -0.0]))) == hash(Bias(0.0, np.array([0.0, 0.0])))


def test_records_do_not_freeze_the_callers_arrays():
    from fdi.faults import Bias

    value = np.array([1.0, 2.0])
    Bias(0.0, value)
    value[0] = 3.0  # still the caller's, still writable
