"""The package's layering, read from the source with :mod:`ast`.

Two rules: no import circle among the modules of ``flexarm/`` and
``control/`` (installed as ``flexarm.control``), counting imports made inside
functions too; and a lower layer never imports a higher one. The layers, from
the bottom: the base modules every package may use (:data:`BASE`),
``flexarm.links``, the rest of ``flexarm`` (with ``flexarm.contact`` and
``flexarm.adam``), ``flexarm.control``, and the command line
(``flexarm.cli``, ``flexarm.__main__``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Modules below every package (they import only each other).
BASE = {
    "flexarm.exceptions",
    "flexarm.validation",
    "flexarm.sizes",
    "flexarm.spec",
    "flexarm._proxsuite",
}
ENTRY = {"flexarm.cli", "flexarm.__main__"}


def _modules() -> dict[str, Path]:
    mods = {}
    for folder, package in (("flexarm", "flexarm"), ("control", "flexarm.control")):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder)
            if folder == "flexarm" and rel.parts[0] == "control":  # the symlink to control/
                continue
            parts = [package, *rel.with_suffix("").parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _targets(name: str, path: Path, node) -> set[str]:
    """The flexarm modules one import statement of module ``name`` loads."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names if a.name in MODULES}
    if node.level:
        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module or ""
    subs = {f"{module}.{a.name}" for a in node.names} & set(MODULES)
    names_only = len(subs) < len(node.names)  # some names are attributes of ``module``
    return subs | ({module} if names_only and module in MODULES else set())


def _graph() -> dict[str, set[str]]:
    graph = {}
    for name, path in MODULES.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                deps |= _targets(name, path, node)
        graph[name] = deps - {name}
    return graph


GRAPH = _graph()


def _layer(name: str) -> int:
    if name in BASE:
        return 0
    if name == "flexarm.links" or name.startswith("flexarm.links."):
        return 1
    if name in ENTRY:
        return 4
    if name == "flexarm.control" or name.startswith("flexarm.control."):
        return 3
    return 2


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_the_package():
    """The parser finds the modules and known imports (so the rules below can fail)."""
    assert {"flexarm.model", "flexarm.control.scenario", "flexarm.links.chains"} <= set(GRAPH)
    assert "flexarm.control.compliant" in GRAPH["flexarm.control.scenario"]
    assert "flexarm.links.chains" in GRAPH["flexarm.urdf_swap"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle():
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_lower_layers_never_import_higher_ones(name):
    up = sorted(d for d in GRAPH[name] if _layer(d) > _layer(name))
    assert up == [], f"{name} (layer {_layer(name)}) imports {up}"
