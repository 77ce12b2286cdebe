"""The structure: folders in one order, no import circle, a vocabulary below everything,
records that behave.

The folder rule (docs/architecture.md): each folder of ``fdi`` may import only the folders
on the rows below it, and the folders of one row know nothing of each other (the world,
the observers and the control meet only in the control loop, ``fdi.sim.loop``). Every
import counts: at module level, inside a function, and for type checking only.
"""

from __future__ import annotations

import ast
import pickle
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import fdi

from .conftest import CONFIGS, ROOT

PACKAGE = ROOT / "fdi"

# bottom to top; a folder may import the folders of the rows below its own
LAYERS: tuple[tuple[str, ...], ...] = (
    ("core",),
    ("io",),
    ("model",),
    ("world", "observers", "control"),
    ("sim", "logs", "pipeline"),
    ("config",),
    ("figures",),
    ("campaign",),
    ("cli",),
)
# the root modules: the version is read by anything; the package's face, `python -m fdi`
# (__main__, the console scripts' dispatcher) and the old paths of fdi 0.2 (read by the
# four package faces that took an old module's name) sit on top
ANYWHERE = {"_version"}
FACES_MAY_IMPORT = {"_legacy"}


def _module_name(package: Path, path: Path) -> str:
    parts = list(path.relative_to(package).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def module_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """module -> the fdi modules it imports (dotted from the package; '' is the package's
    own __init__), from every import statement of its code."""
    files = {_module_name(package, p): p for p in package.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        here = name.split(".") if name else []
        pkg = here if path.name == "__init__.py" else here[:-1]
        out: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = pkg[: len(pkg) - (node.level - 1)]
                mod = ".".join([*base, *([node.module] if node.module else [])])
                for alias in node.names:
                    sub = f"{mod}.{alias.name}" if mod else alias.name
                    out.add(sub if sub in files else mod)
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("fdi."):
                out.add(node.module.removeprefix("fdi."))
            elif isinstance(node, ast.Import):
                out.update(a.name.removeprefix("fdi.") for a in node.names if a.name[:4] == "fdi.")
        graph[name] = {m for m in out if m in files and m != name}
    return graph


def _folder(module: str) -> str:
    return module.split(".")[0] if "." in module else module


def wrong_way_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import that breaks the folder rule, as 'module -> module (why)'."""
    row = {folder: i for i, folders in enumerate(LAYERS) for folder in folders}
    bad = []
    for mod, deps in sorted(graph.items()):
        src = _folder(mod)
        for dep in sorted(deps):
            dst = _folder(dep)
            if src == dst or dst in ANYWHERE:
                continue
            face = mod in ("", *row) and dst in FACES_MAY_IMPORT
            if face or mod in ("", "__main__") or (mod == "_legacy" and dst in row):
                continue
            if src not in row or dst not in row:
                bad.append(f"{mod} -> {dep} (a root module outside the rule)")
            elif row[dst] >= row[src]:
                why = "on the same row as" if row[dst] == row[src] else "above"
                bad.append(f"fdi.{mod} -> fdi.{dep} ({dst} is {why} {src})")
    return bad


def import_circle(graph: dict[str, set[str]]) -> list[str] | None:
    """The first import circle among the modules, or None."""
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return [*path[path.index(dep) :], dep] if dep in path else [node, dep]
            if dep not in state:
                found = visit(dep, [*path, dep])
                if found:
                    return found
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node, [node])
            if found:
                return found
    return None


def test_every_folder_imports_only_the_folders_below_it():
    graph = module_graph()
    assert {_folder(m) for m in graph} == {f for row in LAYERS for f in row} | {
        "",
        "__main__",
        "_legacy",
        "_version",
    }
    assert wrong_way_imports(graph) == []


def test_no_import_circle_in_the_package():
    graph = module_graph()
    graph.pop("")
    assert import_circle(graph) is None


def test_the_rule_catches_a_planted_wrong_way_import(tmp_path):
    # the rule can fail: a copy of the package where the error family imports the console
    copy = tmp_path / "fdi"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    errors = copy / "core" / "errors.py"
    errors.write_text(errors.read_text() + "\nfrom ..cli.console import log  # planted\n")
    world = copy / "world" / "faults.py"
    world.write_text(world.read_text() + "\nfrom ..observers import thresholds  # planted\n")
    assert wrong_way_imports(module_graph(copy)) == [
        "fdi.core.errors -> fdi.cli.console (cli is above core)",
        "fdi.world.faults -> fdi.observers.thresholds (observers is on the same row as world)",
    ]


def test_the_vocabulary_imports_only_numpy_and_numba():
    allowed = {"numpy", "numba", "typing_extensions"}  # the last for type checking only
    stdlib = set(sys.stdlib_module_names)
    for path in (PACKAGE / "core").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and not node.level
                else []
            )
            for name in names:
                top = name.split(".")[0]
                assert top in stdlib or top in allowed, (path.name, name)


@pytest.mark.parametrize(
    "module",
    [
        "fdi.observers.pi_observer",
        "fdi.observers.momentum_observer",
        "fdi.control.impedance_controller",
        "fdi.world.plant",
        "fdi.sim.compiled_engine",
    ],
)
def test_the_numerical_core_does_not_import_the_config_layer(module):
    # numba itself imports PyYAML (to read its own optional .numba_config.yaml), so what is
    # checked is that none of fdi's YAML-reading modules is loaded
    code = f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith('fdi')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = eval(out.stdout)
    for banned in ("fdi.config", "fdi.io.yaml", "fdi.cli", "fdi.figures", "fdi.campaign"):
        assert not [m for m in loaded if m == banned or m.startswith(banned + ".")], loaded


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
    from fdi.world.faults import Bias

    assert Bias(0.0, np.array([0.0, -0.0])) == Bias(0.0, np.array([0.0, 0.0]))
    assert hash(Bias(0.0, np.array([0.0, -0.0]))) == hash(Bias(0.0, np.array([0.0, 0.0])))


def test_records_do_not_freeze_the_callers_arrays():
    from fdi.world.faults import Bias

    value = np.array([1.0, 2.0])
    Bias(0.0, value)
    value[0] = 3.0  # still the caller's, still writable


def test_the_public_api_is_importable_by_name():
    for name in fdi.__all__:
        assert getattr(fdi, name) is not None, name
    assert sorted(dir(fdi)) == sorted(fdi.__all__)


@pytest.mark.parametrize(
    ("old", "name", "new"),
    [
        ("fdi.records", "Config", "fdi.sim.experiment"),
        ("fdi.records", "ObserverConfig", "fdi.observers.pi_params"),
        ("fdi.observer", "FaultObserver", "fdi.observers.pi_observer"),
        ("fdi.plant", "Plant", "fdi.world.pinocchio_plant"),
        ("fdi.gains", "design_null_space", "fdi.control.null_space"),
        ("fdi.engine", "advance", "fdi.sim.compiled_engine"),
    ],
)
def test_an_old_module_path_still_imports_and_warns(old, name, new):
    code = (
        "import importlib, warnings; warnings.simplefilter('error'); "
        f"m = importlib.import_module({old!r})"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1 and "DeprecationWarning" in out.stderr, out.stderr
    assert f"the module {old} is deprecated since fdi 0.3" in out.stderr
    code = (
        "import importlib, warnings; warnings.simplefilter('ignore'); "
        f"m = importlib.import_module({old!r}); new = importlib.import_module({new!r}); "
        f"assert getattr(m, {name!r}) is getattr(new, {name!r})"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_name_the_old_sim_module_had_is_read_from_the_package_and_warns():
    import fdi.sim

    with pytest.warns(DeprecationWarning, match=r"^fdi\.sim\.simulate is deprecated since fdi "):
        assert fdi.sim.simulate is fdi.simulate
    with pytest.raises(AttributeError, match=r"module 'fdi\.sim' has no attribute 'nothing'"):
        fdi.sim.nothing  # noqa: B018


def test_the_architecture_doc_is_drawn_from_the_code():
    import re

    text = (ROOT / "docs" / "architecture.md").read_text()
    # the rule table: the same rows as LAYERS, top row first
    rows = re.findall(r"^\| (\d) \| ((?:`\w+`(?:, )?)+) \|", text, flags=re.M)
    assert [tuple(re.findall(r"`(\w+)`", cells)) for _, cells in rows] == list(LAYERS[::-1])
    # every arrow of the drawing is a folder import the code has
    graph = module_graph()
    imports = {(_folder(a), _folder(b)) for a, deps in graph.items() for b in deps}
    drawing = text.split("```mermaid")[1].split("```")[0]
    for src, targets in re.findall(r"^\s+(\w+) --> ([\w &]+)$", drawing, flags=re.M):
        for dst in targets.split(" & "):
            assert (src, dst.strip()) in imports, f"{src} --> {dst}"
    # the rooms table names every module of every folder
    rooms = dict(re.findall(r"^\| `(\w+)` \| (.+) \|$", text.split("## Rooms")[1], flags=re.M))
    for folder in (f for row in LAYERS for f in row):
        modules = {p.stem for p in (PACKAGE / folder).glob("*.py")} - {"__init__"}
        named = set(re.findall(r"`(\w+)`", rooms[folder]))
        assert modules <= named, (folder, sorted(modules - named))


def test_editing_a_kernel_in_a_subpackage_changes_the_cache_key(tmp_path):
    # the compiled kernels' cache folder is keyed by every module of every subpackage: a
    # copy keys the same, and one edited kernel two levels down keys anew
    from fdi.core.jit import source_digest

    copy = tmp_path / "fdi"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_digest(copy) == source_digest(PACKAGE)
    kernel = copy / "observers" / "momentum_kernel.py"
    kernel.write_text(kernel.read_text() + "\n# edited\n")
    assert source_digest(copy) != source_digest(PACKAGE)


@pytest.mark.parametrize("command", ["sim", "diagnose", "campaign", "init", "robots"])
def test_help_loads_neither_pinocchio_nor_numba(command):
    # --help answers from the parser alone (issue 25: it took 1-2 s loading the layers);
    # the heavy layers load once a command runs
    code = (
        "import sys, contextlib, io\n"
        f"from fdi.cli.{command} import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['--help']) == 0\n"
        "names = ('pinocchio', 'numba', 'scipy', 'matplotlib')\n"
        "heavy = sorted(m for m in names if m in sys.modules)\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
