"""The package's layers (ARCHITECTURE.md): every module imports only from its own layer or the
layers below, the import graph has no cycle, and every module imports alone in a fresh
interpreter.

The imports are read from the source (``ast``), all of them: at the top of a module and inside
functions alike (a function-level import dodges a cycle at import time but is an upward
dependency all the same). Only imports under ``if TYPE_CHECKING:`` are left out: they never run.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import tumbler
from subprocess_env import subprocess_env

PACKAGE = Path(tumbler.__file__).resolve().parent

#: The layers, lowest first. A module may import modules of its own layer and of lower ones;
#: "tumbler" (the package's __init__, which only gathers public names) is above them all.
#: A name stands for the module and, for a subpackage, every module in it.
# fmt: off
LAYERS = [
    ("foundations", ["tumbler._core", "tumbler.validation", "tumbler._provenance",
                     "tumbler._progress", "tumbler._build_info"]),
    ("analysis", ["tumbler.analysis"]),
    ("model", ["tumbler.drum", "tumbler.contact", "tumbler.materials", "tumbler.mesh",
               "tumbler.simulation"]),
    ("setup", ["tumbler.setup"]),
    ("recording", ["tumbler.recording"]),
    ("io", ["tumbler.io"]),
    ("continuation", ["tumbler.continuation"]),
    ("experiments", ["tumbler.presets", "tumbler.experiment"]),
    ("run_summary", ["tumbler.run_summary"]),
    ("sweeps", ["tumbler.sweeps"]),
    ("cli", ["tumbler.cli", "tumbler.__main__"]),
    ("package", ["tumbler"]),
]
# fmt: on

#: Of the engine-side layers, analysis may import only these (numpy/scipy code on arrays).
ANALYSIS_MAY_IMPORT = ("tumbler.analysis", "tumbler.validation")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def package_modules() -> dict[str, Path]:
    """The package's Python modules (``_build_info``, written at build time, aside)."""
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if p.name != "_build_info.py"}


#: Modules that are no Python source: the compiled engine, the build record.
OTHER_MODULES = {"tumbler._core", "tumbler._build_info"}


def layer_of(module: str) -> int:
    best, index = -1, None
    for k, (_, names) in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, index = len(name), k
    if index is None:
        raise AssertionError(f"{module} is in no layer: add it to LAYERS (and ARCHITECTURE.md)")
    return index


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imported_modules(source: str, module: str, is_package: bool) -> set[str]:
    """The tumbler modules ``module`` imports (``from tumbler import x`` counts as importing
    ``tumbler.x`` when that is a module, else ``tumbler`` itself)."""
    known = package_modules()
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "tumbler")
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against this module's package
                package = module if is_package else module.rpartition(".")[0]
                for _ in range(node.level - 1):
                    package = package.rpartition(".")[0]
                base = f"{package}.{base}" if base else package
            if base.split(".")[0] == "tumbler":
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    found.add(sub if sub in known or sub in OTHER_MODULES else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(source))
    found.discard(module)
    return found


def import_graph() -> dict[str, set[str]]:
    return {
        name: imported_modules(path.read_text(), name, path.name == "__init__.py")
        for name, path in package_modules().items()
    }


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    problems = []
    for module, targets in sorted(graph.items()):
        here = layer_of(module)
        for target in sorted(targets):
            there = layer_of(target)
            if there > here:
                problems.append(
                    f"{module} ({LAYERS[here][0]}) imports {target} "
                    f"({LAYERS[there][0]}), a higher layer"
                )
            if LAYERS[here][0] == "analysis" and not target.startswith(ANALYSIS_MAY_IMPORT):
                problems.append(
                    f"{module} (analysis) imports {target}: analysis is numpy/scipy "
                    "code on arrays and imports no engine module"
                )
    return problems


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The cycles a depth-first search meets (each as the path that closes it)."""
    found, state, path = [], {}, []

    def visit(node: str) -> None:
        state[node] = "open"
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == "open":
                found.append([*path[path.index(target) :], target])
            elif target not in state:
                visit(target)
        path.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return found


def test_the_layer_table_covers_every_module():
    for module in package_modules():
        layer_of(module)  # raises for a module in no layer


def test_no_module_imports_a_higher_layer():
    assert upward_imports(import_graph()) == []


def test_the_import_graph_has_no_cycle():
    # The package's __init__ imports its submodules, and every submodule's import runs the
    # package first: that edge is Python's, not a dependency, so the package is left out.
    graph = {
        m: {t for t in ts if t != "tumbler"} for m, ts in import_graph().items() if m != "tumbler"
    }
    assert cycles(graph) == []


def test_the_checks_catch_an_upward_import_and_a_cycle():
    """The checks themselves: an upward import (the simulation importing the recording layer)
    and a cycle are found."""
    graph = import_graph()
    graph["tumbler.simulation"] = graph["tumbler.simulation"] | {"tumbler.recording"}
    assert any(
        p.startswith("tumbler.simulation (model) imports tumbler.recording")
        for p in upward_imports(graph)
    )
    assert cycles(graph)
    source = "def f():\n    from tumbler.io import hdf5\n"  # inside a function counts too
    assert imported_modules(source, "tumbler.drum", False) == {"tumbler.io.hdf5"}
    guarded = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import tumbler.cli\n"
    assert imported_modules(guarded, "tumbler.drum", False) == set()
    leaky = {"tumbler.analysis.fits": {"tumbler.simulation"}}
    assert any("imports no engine module" in p for p in upward_imports(leaky))


#: Run in one fresh interpreter: for each module, forget every tumbler module imported so far
#: (the compiled engine aside: an extension module cannot be loaded twice), import that module
#: first, and report what fails. Cycles between tumbler modules show exactly as in a fresh
#: interpreter per module (they depend only on which tumbler module comes first), at the cost
#: of one start-up instead of one per module (each loads numpy, scipy, h5py, matplotlib).
IMPORT_EACH_FIRST = """
import importlib, json, sys, traceback
failed = {}
for module in json.loads(sys.argv[1]):
    for name in [n for n in sys.modules if n.split(".")[0] == "tumbler" and n != "tumbler._core"]:
        del sys.modules[name]
    try:
        importlib.import_module(module)
    except BaseException:
        failed[module] = traceback.format_exc(limit=-3)
print(json.dumps(failed))
"""


def test_every_module_imports_alone():
    """Each module imported first (before any other tumbler module), in a fresh interpreter."""
    modules = sorted(package_modules())
    r = subprocess.run([sys.executable, "-c", IMPORT_EACH_FIRST, json.dumps(modules)],
                       env=subprocess_env(), capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    failed = json.loads(r.stdout.strip().splitlines()[-1])
    assert failed == {}, "\n".join(f"{m}:\n{tb}" for m, tb in failed.items())


def test_a_module_imports_alone_in_its_own_interpreter():
    """The bottom layer with nothing else: the engine's module loads no upper layer (no
    scipy, h5py or matplotlib either)."""
    code = (
        "import sys, tumbler.simulation; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('tumbler', 'scipy', 'h5py', 'matplotlib')))"
    )
    r = subprocess.run([sys.executable, "-c", code], env=subprocess_env(), capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    loaded = set(ast.literal_eval(r.stdout.strip().splitlines()[-1]))
    assert loaded == {"tumbler", "tumbler._core", "tumbler._provenance", "tumbler.contact",
                      "tumbler.drum", "tumbler.mesh", "tumbler.simulation",
                      "tumbler.validation"}  # fmt: skip
