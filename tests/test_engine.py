"""The compiled engine against the reference engine (Pinocchio in Python), its oracle.

Both run the same control step; they differ in who computes the model terms and
integrates the plant. On every shipped config, and on variants that reach the other
paths (a state-dependent hand, sensor and velocity noise, a noise fault, a rotation task),
they give identical alarms, detection times and isolation, and series within 1e-10.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Mapping

import numpy as np
import pytest

import fdi
from fdi.core.series import SERIES

from .conftest import CONFIGS, assert_close

SHORT = ["simulation.horizon=0.6", "fault.onset=0.3"]
VARIANTS = {
    "hand+noise": [
        "interaction={kind: hand, stiffness: 400.0, damping: 30.0, offset: [0.02, -0.01]}",
        "plant.force_noise_std=0.3",
        "plant.velocity_noise_std=1.0e-3",
        "observer.uncertainty.force_bound=1.5",
    ],
    "noise fault": ["fault={kind: noise, onset: 0.3, std: 10.0}"],
    "sine trajectory": ["trajectory={kind: sine, amplitude: [0.01, 0.02], frequency: 2.0}"],
    "semi-implicit Euler": ["plant.integrator=semi_implicit"],
}
CASES = [(p.stem, []) for p in sorted(CONFIGS.glob("*.yaml"))]
CASES += [("reyes_kelly", v) for v in VARIANTS.values()]
CASES += [
    ("kinova", ["plant.integrator=semi_implicit"]),  # continuous joints: q on the circle
    (
        "ur5",
        [
            "robot.task=xyzrpy",
            "fault.value=[10.0, 8.0, -6.0, 1.0, -0.5, 0.5]",
            "interaction={kind: tanh, amplitude: [20.0, 15.0, -10.0, 1.0, 1.0, 1.0], rate: 0.2}",
        ],
    ),
]


def _same_series(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray]) -> None:
    for s in SERIES:
        x, y = a[s.name], b[s.name]
        if s.boolean:
            np.testing.assert_array_equal(x, y, err_msg=s.name)
        else:
            scale = max(1.0, float(np.abs(y).max()))
            assert_close(x, y, rtol=0, atol=1e-10 * scale, err_msg=s.name)


def _same(a: fdi.RunResult, b: fdi.RunResult) -> None:
    for key in ("detected", "detection_time", "isolated_axes", "false_alarms"):
        assert getattr(a.summary, key) == getattr(b.summary, key), key
    _same_series(a.series, b.series)


@pytest.mark.parametrize(("name", "extra"), CASES, ids=lambda x: x if isinstance(x, str) else "")
def test_compiled_engine_matches_the_reference_engine(name, extra):
    cfg = fdi.load_config(CONFIGS / f"{name}.yaml", [*SHORT, *extra])
    robot = cfg.robot.build()
    for scenario in ("healthy", "accommodated"):
        fast = fdi.simulate(cfg, scenario, robot=robot, engine="compiled")
        slow = fdi.simulate(cfg, scenario, robot=robot, engine="reference")
        assert fast.summary.engine == "compiled" and slow.summary.engine == "reference"
        _same(fast, slow)
    assert fast.summary.detected  # the comparison covers the alarm and accommodation


def test_an_arm_the_kernels_do_not_handle_runs_on_the_reference_engine(tmp_path, caplog):
    # a planar base joint (x, y, theta in one joint) in front of a revolute joint
    urdf = (CONFIGS.parent / "robots" / "reyes_kelly.urdf").read_text()
    urdf = urdf.replace('type="revolute"', 'type="planar"', 1)
    (tmp_path / "planar.urdf").write_text(urdf)
    text = (CONFIGS / "reyes_kelly_ideal.yaml").read_text()
    text = text.replace("../robots/reyes_kelly.urdf", str(tmp_path / "planar.urdf"))
    (tmp_path / "planar.yaml").write_text(text)
    cfg = fdi.load_config(
        tmp_path / "planar.yaml",
        ["simulation.horizon=0.05", "initial.q=[0.0, 0.0, -0.5, 1.5]", "observer.lambda=300.0"],
    )
    assert cfg.robot.build().compiled is None
    with caplog.at_level(logging.WARNING, logger="fdi"):
        r = fdi.simulate(cfg, "healthy")
    assert r.summary.engine == "reference" and r.completed
    lines = [rec.getMessage() for rec in caplog.records]
    assert len(lines) == 1 and "running the reference engine" in lines[0]
    assert "joint1 (JointModelPlanar)" in lines[0]


def test_a_first_call_that_compiles_says_so_and_one_that_loads_says_nothing(caplog):
    import time

    from fdi.core.jit import COMPILE_ESTIMATE, compile_notice

    caplog.set_level("WARNING", logger="fdi")
    with compile_notice(after=0.05):
        time.sleep(0.3)  # as long as a compile, relative to `after`
    assert [r.getMessage() for r in caplog.records] == [
        "fdi: compiling the engine for this machine, once per version of fdi and kind of run "
        f"({COMPILE_ESTIMATE}; later runs load it in seconds) ...",
        "fdi: compiled in 0 s",
    ]
    caplog.clear()
    with compile_notice(after=5.0):
        pass  # a cache load: quicker than `after`
    assert caplog.records == []


def test_a_live_loops_first_call_says_its_own_estimate(monkeypatch):
    # a Diagnoser's or a controller's call compiles in seconds, not the run's half minute
    import numba

    from fdi.core import jit

    said = []

    @contextlib.contextmanager
    def notice(after=2.0, estimate=jit.COMPILE_ESTIMATE):
        said.append(estimate)
        yield

    monkeypatch.setattr(jit, "compile_notice", notice)
    twice = numba.njit(lambda x: 2.0 * x)
    assert jit.entry_point(twice, 1.5)(1.5) == 3.0
    assert jit.entry_point(twice, 2.5)(2.5) == 5.0  # compiled already: no notice
    # a whole run's loop, as packed_entry's, says the run's estimate
    assert jit.entry_point(twice, 2, estimate=jit.COMPILE_ESTIMATE)(2) == 4.0
    assert said == [jit.ENTRY_ESTIMATE, jit.COMPILE_ESTIMATE]
    assert jit.ENTRY_ESTIMATE == "about ten seconds of CPU"


def test_a_kernel_compiled_for_kernels_only_refuses_a_python_call():
    # without its CPython wrapper, a call from Python would jump into code that expects
    # unboxed arguments (a crash); the dispatcher refuses it with one line instead
    from fdi.core.errors import FdiError
    from fdi.core.linalg import norm2

    with pytest.raises(FdiError) as e:
        norm2(np.ones(3))
    assert str(e.value) == (
        "fdi.core.linalg.norm2 is compiled to be called from fdi's kernels only; call the "
        "Python function that wraps it, or its .py_func"
    )
    assert norm2.py_func(np.ones(4)) == 2.0  # the maths itself, in Python


def test_a_run_whose_plant_is_outside_takes_one_sample_per_call():
    # the MuJoCo engine's loop: advance samples once and leaves the plant to its caller
    from fdi.sim.compiled_engine import advance
    from fdi.sim.run import OK
    from fdi.sim.setup import build_run

    R = build_run(fdi.load_config(CONFIGS / "reyes_kelly.yaml"), "fault").run
    sensed = R._replace(params=R.params._replace(sensed=True))
    q0 = R.q.copy()
    advance(sensed, R.params.steps)
    assert R.status[0] == 1 and R.status[1] == OK
    assert np.array_equal(R.q, q0) and np.array_equal(R.q_prev, q0)  # the plant not moved
    advance(R, 3)  # the same run, its plant inside: two more samples and periods
    assert R.status[0] == 3 and not np.array_equal(R.q, q0)


def _said_by(args: list[str], cwd, env: dict[str, str] | None = None) -> list[str]:
    """The words a fresh Python process printed, run with ``args`` in ``cwd``."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
        timeout=120, check=True,
    )  # fmt: skip
    return done.stdout.split()


def test_the_same_sources_elsewhere_load_the_compiled_kernels(tmp_path):
    # a clone's tests beside an installed wheel: the cache is keyed by content, not path
    import shutil
    from pathlib import Path

    package = Path(fdi.__file__).parent
    copy = tmp_path / "elsewhere"
    shutil.copytree(package, copy / "fdi", ignore=shutil.ignore_patterns("__pycache__"))
    probe = (
        "import numpy as np, fdi; from fdi.core.linalg import matmul; "
        "matmul(np.eye(3), np.eye(3), np.zeros((3, 3))); "
        "print(fdi.__file__, sum(matmul.stats.cache_hits.values()), "
        "sum(matmul.stats.cache_misses.values()))"
    )
    env = {**os.environ, "FDI_CACHE_DIR": str(tmp_path / "cache")}
    said = [
        _said_by(["-c", probe], tmp_path, {**env, "PYTHONPATH": str(root)})
        for root in (package.parent, copy)
    ]
    assert said[0][0] == str(package / "__init__.py") and said[0][1:] == ["0", "1"]
    assert said[1][0] == str(copy / "fdi" / "__init__.py") and said[1][1:] == ["1", "0"]


_LINKED = """
import numba
from fdi.core.jit import kernel, subkernel


@subkernel
def inner(a, i):
    return a[i] * 2.0


@kernel
def outer(a):
    return inner(a, 0) + inner(a, 1)


@numba.njit
def inner_numba(a, i):
    return a[i] * 2.0


@numba.njit
def outer_numba(a):
    return inner_numba(a, 0) + inner_numba(a, 1)
"""


def test_the_kernels_a_kernel_links_in_are_internal_to_it(tmp_path, monkeypatch):
    # internal, LLVM may drop the record leaves a callee does not read and inline it;
    # numba's own compiles elsewhere in the process keep numba's linkonce_odr and their
    # own optimisation
    import importlib.util

    from numba.core.codegen import CPUCodeLibrary

    import fdi.core.codegen as codegen

    optimize = codegen.NUMBAS["_optimize_final_module"]
    assert CPUCodeLibrary._optimize_final_module.__wrapped__ is optimize
    seen: dict[str, dict[str, str]] = {}

    def spy(library):
        seen[library.name] = {
            fn.name: fn.linkage.name
            for fn in library._final_module.functions
            if not fn.is_declaration
        }
        optimize(library)

    monkeypatch.setattr(CPUCodeLibrary, "_optimize_final_module", codegen._internal_callees(spy))
    (tmp_path / "linked.py").write_text(_LINKED)
    spec = importlib.util.spec_from_file_location("linked", tmp_path / "linked.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    a = np.array([1.5, -0.25])
    assert mod.outer(a) == mod.outer_numba(a) == 2.5

    def linkages(library, name):
        return {link for fn, link in seen[library].items() if f"{len(name)}{name}B" in fn}

    assert linkages("outer", "inner") == {"internal"}, seen
    # the subkernel's own module is left to its callers to optimise; the kernel's is not
    assert "inner" not in seen and "inner_numba" in seen, seen
    assert linkages("outer", "outer") == {"external"}, seen  # its own, and its wrapper
    assert linkages("outer_numba", "inner_numba") == {"linkonce_odr"}, seen


_TYPED = """
import numba
from fdi.core.jit import kernel


@kernel
def mixed(a, i):
    return a[i] * a[i + 1] - a[i] / a[i + 1] + abs(a[i])


@numba.njit
def mixed_numba(a, i):
    return a[i] * a[i + 1] - a[i] / a[i + 1] + abs(a[i])
"""


def test_the_typing_of_builtin_calls_is_remembered_inside_fdis_compiles_only(tmp_path, monkeypatch):
    # numba types a builtin call again at each pass of type inference and in lowering,
    # trying every template each time; inside fdi's compiles each distinct call is typed
    # once, numba's own compiles elsewhere in the process are left to numba
    import importlib.util
    from collections import Counter

    from numba.core.types import functions

    import fdi.core.call_types as call_types

    numbas = functions.BaseFunction.get_call_type.__wrapped__
    typed: dict[bool, Counter] = {True: Counter(), False: Counter()}

    def spy(self, context, args, kws):
        from fdi.core import codegen

        if type(self) is functions.Function:
            typed[codegen.inside()][(self.typing_key, tuple(args))] += 1
        return numbas(self, context, args, kws)

    monkeypatch.setattr(call_types, "_seen", {})
    monkeypatch.setattr(functions.BaseFunction, "get_call_type", call_types.remembered(spy))
    (tmp_path / "typed.py").write_text(_TYPED)
    spec = importlib.util.spec_from_file_location("typed", tmp_path / "typed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    a = np.array([1.5, -0.25, 4.0])
    assert mod.mixed(a, 0) == mod.mixed_numba(a, 0) == 1.5 * -0.25 - 1.5 / -0.25 + 1.5
    assert typed[True] and set(typed[True].values()) == {1}, typed[True]
    assert max(typed[False].values()) > 1, typed[False]  # numba's own: typed again


_TWINS = """
import sys
import numpy as np
from fdi.core.jit import kernel


@kernel
def twice(a, i):
    return a[i] * 2.0


@kernel
def total(a, i):
    return twice(a, i) + twice(a, i + 1)


@kernel
def spread(a, i):
    return twice(a, i) - twice(a, i + 1)


a = np.array([1.5, -0.25])
first = sys.argv[1] == "first"
out = total(a, 0) if first else spread(a, 0)
inner = twice._inner
sig = next(iter(inner.overloads))
pending = getattr(inner.overloads[sig].library, "_fdi_pending", None) is not None
print(out, len(twice.overloads), len(inner.overloads), pending, twice(a, 1),
      sum(inner.stats.cache_hits.values()), sum(twice.stats.cache_hits.values()))
"""


def test_a_kernel_called_from_kernels_is_compiled_without_its_python_entry(tmp_path):
    # its inner twin: no Python entry, no machine code of its own, cached as a module
    # that a later process's new caller links in; called from Python, the kernel itself
    (tmp_path / "twins.py").write_text(_TWINS)
    said = [_said_by([str(tmp_path / "twins.py"), which], tmp_path) for which in ("first", "later")]
    # total, then: twice compiled only as the twin, its code pending, then from Python
    assert said[0] == ["2.5", "0", "1", "True", "-0.5", "0", "0"]
    # spread, in a later process: the twin's module loaded from the cache, and the
    # kernel's own machine code too
    assert said[1] == ["3.5", "0", "1", "True", "-0.5", "1", "1"]


_CONSTANTS = """
import numpy as np
from fdi.core.jit import kernel, subkernel

SECOND = 1


@subkernel
def scaled(a, i, double):
    return a[i] * (2.0 if double else 1.0)


@subkernel
def pick(pair, k):
    return pair[k]  # a tuple of mixed types: typed only for a constant k


@kernel
def total(a, i):
    return scaled(a, 0, True) + scaled(a, SECOND, False) + scaled(a, i, i > 0)


@kernel
def mixed(x):
    return pick((x, 3), 0) + pick((x, 3), 1)


a = np.array([1.5, -0.25, 4.0])
print(total(a, 2), mixed(0.5), len(scaled.overloads), len(pick.overloads))
print(*(str(s) for s in scaled.overloads))
"""


def test_a_kernel_called_with_constants_is_compiled_once_for_their_types(tmp_path):
    # numba would compile scaled three times (for 0 and True, SECOND and False, and the
    # variables); the constants convert to one int64, bool signature. pick types only for
    # a constant index, so it is compiled for each constant, as numba would.
    (tmp_path / "constants.py").write_text(_CONSTANTS)
    said = _said_by([str(tmp_path / "constants.py")], tmp_path)
    assert said[:4] == [str(1.5 * 2.0 - 0.25 + 4.0 * 2.0), "3.5", "1", "2"]
    assert " ".join(said[4:]) == "(Array(float64, 1, 'C', False, aligned=True), int64, bool)"


_UNCOMPILED = """
import sys
import numpy as np
import fdi

cfg = fdi.load_config(sys.argv[1], sys.argv[3:])
r = fdi.simulate(cfg, "accommodated")
assert r.summary.engine == "compiled"
np.savez(sys.argv[2], **r.series)
"""


def test_the_compiled_engine_gives_its_python_sources_results(tmp_path):
    # NUMBA_DISABLE_JIT, numba's debugging switch: the same kernels run as Python (the run
    # unpacked, numpy's element reads and writes). Compiled, with fdi's changes to numba's
    # typing, lowering and passes, they give the same series (here to the bit).
    import subprocess
    import sys

    extra = ["simulation.horizon=0.12", "fault.onset=0.04"]
    (tmp_path / "uncompiled.py").write_text(_UNCOMPILED)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    path = tmp_path / "uncompiled.npz"
    command = [sys.executable, str(tmp_path / "uncompiled.py")]
    command += [str(CONFIGS / "reyes_kelly.yaml"), str(path), *extra]
    subprocess.run(command, env=env, cwd=tmp_path, check=True, timeout=120)
    python = np.load(path)
    compiled = fdi.simulate(fdi.load_config(CONFIGS / "reyes_kelly.yaml", extra), "accommodated")
    assert float(np.abs(compiled.series["w"][-1]).max()) > 0.0  # the estimate moved
    _same_series(compiled.series, python)
