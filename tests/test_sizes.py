"""Room sizes of the house, read from the source with :mod:`ast` (issue 25's rules).

No module of ``flexarm/``, ``control/`` or ``cli/`` over :data:`MAX_MODULE_LINES`
lines; no function over :data:`MAX_FUNCTION_LINES` lines unless its docstring
says why (a sentence starting ``Long because``), and at most
:data:`MAX_LONG_FUNCTIONS` such; and every module has a row in
``docs/modules.md``, the module map. (The packages' import rules and the
number of modules directly in ``control/`` are tests/test_layering.py's.)
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"flexarm": "flexarm", "control": "flexarm.control", "cli": "flexarm.cli"}
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
MAX_LONG_FUNCTIONS = 5
#: What a long function's docstring says.
JUSTIFICATION = "Long because"


def _modules() -> dict[str, Path]:
    out = {}
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = [package, *path.relative_to(ROOT / folder).with_suffix("").parts]
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _long_functions(path: Path) -> list[tuple[str, int, bool]]:
    """``(name, lines, justified)`` of each function of ``path`` over the limit."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            lines = node.end_lineno - node.lineno + 1
            if lines > MAX_FUNCTION_LINES:
                doc = ast.get_docstring(node) or ""
                out.append((f"{path.relative_to(ROOT)}:{node.name}", lines, JUSTIFICATION in doc))
    return out


def test_the_rules_see_the_code():
    """The walk finds the packages and measures (so the rules below can fail)."""
    assert {"flexarm.model", "flexarm.control.scenario.run", "flexarm.cli.main"} <= set(MODULES)
    source = "def f():\n" + "    x = 1\n" * MAX_FUNCTION_LINES
    tmp = ROOT / "build" / "test_sizes_probe.py"
    tmp.parent.mkdir(exist_ok=True)
    tmp.write_text(source)
    try:
        assert _long_functions(tmp) == [("build/test_sizes_probe.py:f", 61, False)]
    finally:
        tmp.unlink()


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_is_over_the_limit(name):
    lines = MODULES[name].read_text().count("\n")
    assert lines <= MAX_MODULE_LINES, f"{name}: {lines} lines"


def test_long_functions_are_few_and_say_why():
    long = [f for path in MODULES.values() for f in _long_functions(path)]
    assert [f for f in long if not f[2]] == []
    assert len(long) <= MAX_LONG_FUNCTIONS, long


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_is_on_the_module_map(name):
    text = (ROOT / "docs" / "modules.md").read_text()
    assert f"`{name}`" in text, f"{name} has no row in docs/modules.md"
