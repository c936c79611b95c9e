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
    "flexarm.input_checks",
    "flexarm.input_files",
    "flexarm.input_numbers",
    "flexarm.rod_section",
    "flexarm.sizes",
    "flexarm.spec",
    "flexarm.spec_file",  # a spec file's TOML, read for flexarm.spec and flexarm.joint_spec
    "flexarm.toml_file",  # a TOML file read with its numbers and nesting checked
    "flexarm._proxsuite",
}
ENTRY = {"flexarm.__main__"}
#: What each package of ``flexarm.control`` may import of the others (the rule
#: of docs/modules.md): laws < scenario < outputs < config < sweep; the link
#: validation above the scenario; the viewer on its own.
CONTROL_RULES = {
    "laws": set(),
    "scenario": {"laws"},
    "outputs": {"laws", "scenario"},
    "config": {"laws", "scenario", "outputs"},
    "sweep": {"laws", "scenario", "outputs", "config"},
    "link_accuracy": {"laws", "scenario", "outputs"},
    "viewer": set(),
}
#: Most modules directly in ``control/`` (the packages hold the rest).
MAX_TOP_CONTROL_MODULES = 12


def _modules() -> dict[str, Path]:
    mods = {}
    folders = (("flexarm", "flexarm"), ("control", "flexarm.control"), ("cli", "flexarm.cli"))
    for folder, package in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder)
            if folder == "flexarm" and rel.parts[0] in ("control", "cli"):  # links, if any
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
    if name in ENTRY or name == "flexarm.cli" or name.startswith("flexarm.cli."):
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
    assert {"flexarm.model", "flexarm.control.scenario.run", "flexarm.links.chains"} <= set(GRAPH)
    assert "flexarm.control.scenario.compliant" in GRAPH["flexarm.control.scenario.run"]
    assert "flexarm.links.chains" in GRAPH["flexarm.urdf_swap"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle():
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_lower_layers_never_import_higher_ones(name):
    up = sorted(d for d in GRAPH[name] if _layer(d) > _layer(name))
    assert up == [], f"{name} (layer {_layer(name)}) imports {up}"


def _control_package(name: str) -> str | None:
    parts = name.split(".")
    return parts[2] if len(parts) > 2 and parts[:2] == ["flexarm", "control"] else None


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _control_package(n)))
def test_control_packages_import_only_the_ones_below(name):
    own = _control_package(name)
    used = {_control_package(d) for d in GRAPH[name]} - {None, own}
    assert used <= CONTROL_RULES[own], f"{name} imports {sorted(used - CONTROL_RULES[own])}"


def test_no_module_of_flexarm_imports_control_or_the_command_line():
    """Inside functions too; ``flexarm/__main__.py`` only calls ``flexarm.cli``."""
    up = {
        name: sorted(d for d in GRAPH[name] if d.startswith(("flexarm.control", "flexarm.cli")))
        for name, path in MODULES.items()
        if path.is_relative_to(ROOT / "flexarm") and name != "flexarm.__main__"
    }
    assert {n: d for n, d in up.items() if d} == {}
    main = GRAPH["flexarm.__main__"]
    assert main and all(d.split(".")[:2] == ["flexarm", "cli"] for d in main), main


def test_every_control_package_has_its_rule_and_the_top_holds_few_modules():
    packages = {p.name for p in (ROOT / "control").iterdir() if (p / "__init__.py").is_file()}
    assert packages == set(CONTROL_RULES)
    top = [p for p in (ROOT / "control").glob("*.py")]
    assert len(top) <= MAX_TOP_CONTROL_MODULES, sorted(p.name for p in top)
