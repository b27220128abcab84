"""The package's layering (docs/architecture.md "Layers", decisions 10 item 2): no import
cycle, no private name imported across modules, and every import pointing down the stages.

The import graph is built from the source with :mod:`ast`, so it counts every import
statement wherever it is — at module level, inside functions (the lazy imports that keep
``smcgen compile`` and loading a cached controller fast) and under ``TYPE_CHECKING`` —
not only the ones a plain ``import smcgen`` happens to execute. ``from smcgen.x import y``
is an edge to ``smcgen.x.y`` when that is a module, else to ``smcgen.x`` (its
``__init__``). The package root ``smcgen/__init__.py`` that Python runs before any
submodule is the public API at the top; it imports only ``errors`` and ``version`` eagerly
(the rest through ``__getattr__``), which ``test_the_package_root_imports_eagerly_only_the_base``
checks.

The analysis is about the process only (decision 69): the SEOM's ε zero assignment and
the observer gains, which depend on controller settings, are designed by
``synthesis/zeros.py`` and ``synthesis/observer.py``, and the pipeline composes them with
the analysis for ``smcgen analyze``. No edge of the graph is excused here: the allow-list
below is empty.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT as REPO

ROOT = REPO / "smcgen"

#: Layers, low to high: a module imports only modules of its own layer or lower (the
#: longest matching prefix names a module's layer). Kept equal to docs/architecture.md.
LAYERS = {
    # base: data, errors and helpers every stage may use
    "smcgen.errors": 0, "smcgen.version": 0, "smcgen.ir": 0, "smcgen.schemes": 0,
    "smcgen.settings": 0, "smcgen.files": 0, "smcgen.budgets": 0, "smcgen.symbolic": 0,
    "smcgen.sx": 0,
    "smcgen.model": 1,        # YAML -> ProcessModel
    "smcgen.analysis": 2,     # ProcessModel -> Analysis
    "smcgen.synthesis": 3,    # Analysis -> ControllerLaw; baselines' designs
    "smcgen.codegen": 4,      # ControllerLaw -> GeneratedCode
    "smcgen.runtime": 5,      # C build and load; the Python references (second engine)
    "smcgen.sim": 6,          # numeric engines, metrics, plots, reports
    "smcgen.pipeline": 7,     # the named stages with context
    "smcgen.scenario": 8,     # scenario runs, Monte Carlo, the true plant
    "smcgen.cli": 9,          # arguments -> pipeline/scenario -> print
    "smcgen": 9,              # the package root: the public API
}

#: Imports excused from the layer order, each with its reason. Empty: see the docstring.
ALLOWED_UPWARD: dict[tuple[str, str], str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for p in ROOT.rglob("*.py"):
        parts = p.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


MODULES = _modules()


def _owner(name: str) -> str:
    """The module a dotted name lives in (``smcgen.a.b.attr`` -> ``smcgen.a.b``)."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _imports(module: str):
    """``(target module, statement, imported name or None, line)`` of every smcgen import."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "smcgen" or alias.name.startswith("smcgen."):
                    yield _owner(alias.name), f"import {alias.name}", None, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source != "smcgen" and not source.startswith("smcgen."):
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                yield (_owner(full if full in MODULES else source),
                       f"from {source} import {alias.name}", alias.name, node.lineno)


EDGES = {m: list(_imports(m)) for m in MODULES}


def _layer(module: str) -> int:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in LAYERS:
            return LAYERS[prefix]
    raise AssertionError(f"{module} has no layer: add it to LAYERS here and to the table "
                         "of docs/architecture.md")


def _where(module: str, line: int) -> str:
    return f"{MODULES[module].relative_to(ROOT.parent)}:{line}"


def test_every_module_has_a_layer():
    for m in MODULES:
        _layer(m)


def test_no_import_cycle():
    graph = {m: sorted({t for t, _, _, _ in EDGES[m] if t != m}) for m in MODULES}
    state: dict[str, int] = {}        # 1 on the current path, 2 done
    cycles = []

    def visit(m, path):
        state[m] = 1
        path.append(m)
        for t in graph[m]:
            if state.get(t) == 1:
                cycles.append(path[path.index(t):] + [t])
            elif t not in state:
                visit(t, path)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycles, "import cycles (counting imports inside functions):\n" + "\n".join(
        " -> ".join(c) for c in cycles)


def test_no_private_name_imported_across_modules():
    bad = [f"{_where(m, line)}: {m}: {stmt}"
           for m in MODULES for t, stmt, name, line in EDGES[m]
           if name and name.startswith("_") and not name.startswith("__") and t != m]
    assert not bad, ("private names imported from another module (make them public, or "
                     "move them to the module that uses them):\n" + "\n".join(bad))


def test_imports_point_down_the_layers():
    bad = []
    for m in MODULES:
        for t, stmt, _, line in EDGES[m]:
            if t == m or (m, t) in ALLOWED_UPWARD:
                continue
            if _layer(t) > _layer(m):
                bad.append(f"{_where(m, line)}: {m} (layer {_layer(m)}): {stmt} -> {t} "
                           f"(layer {_layer(t)})")
    assert not bad, "upward imports (docs/architecture.md, Layers):\n" + "\n".join(bad)


def test_the_allow_list_names_live_edges():
    for m, t in ALLOWED_UPWARD:
        assert any(target == t for target, _, _, _ in EDGES.get(m, ())), \
            f"ALLOWED_UPWARD: {m} -> {t} is no longer imported; remove the entry"


@pytest.mark.parametrize("part, layer", [("settings", 0), ("synthesis", 3), ("emitter", 4),
                                         ("reference", 5)])
def test_scheme_parts_live_in_the_layer_that_resolves_them(part, layer):
    # schemes.py names its parts as "module:attribute" strings, resolved with import_module
    # (not an import statement): the settings by model/schema.py, the synthesis by
    # synthesis/, the emitter by codegen/, the reference by runtime/reference.py.
    from smcgen.schemes import REGISTRY
    for s in REGISTRY.values():
        module = getattr(s, part).partition(":")[0]
        assert module in MODULES, f"{s.name}.{part}: no module {module}"
        assert _layer(module) == layer, (f"{s.name}.{part} = {getattr(s, part)} is in layer "
                                         f"{_layer(module)}, expected {layer}")


def test_the_package_root_imports_eagerly_only_the_base():
    out = subprocess.run([sys.executable, "-c", "import sys, smcgen; print(sorted(m for m in "
                          "sys.modules if m.startswith('smcgen')))"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['smcgen', 'smcgen.errors', 'smcgen.version']"
