"""The documentation (README.md and docs/*.md): its Python runs, its tables are tables.

Every ```python block runs as it is, the blocks of one page in order in one
namespace (like a notebook), in a scratch folder; a page's Markdown tables have
the same number of columns on every row (a ``|`` inside backticks is text), a
separator row under the header, and no blank line splitting them (rows after a
blank line that start no new table, with its own separator, would render as text).
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SEPARATOR = re.compile(r"^\|(\s*:?-+:?\s*\|)+\s*$")


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.M | re.S)


def _cells(row: str) -> int:
    """Columns of a table row, ``|`` inside backticks not counted."""
    row = re.sub(r"`[^`]*`", "x", row.strip())
    row = row.replace("\\|", "x")
    return row.strip("|").count("|") + 1


def table_problems(text: str) -> list[str]:
    """What is wrong with the tables of a Markdown text (empty if nothing)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)  # code is not a table
    lines = text.splitlines()
    problems, i = [], 0
    while i < len(lines):
        if not lines[i].startswith("|"):
            i += 1
            continue
        start = i
        while i < len(lines) and lines[i].startswith("|"):
            i += 1
        rows = lines[start:i]
        if len(rows) < 2 or not SEPARATOR.match(rows[1]):
            problems.append(f"line {start + 1}: rows without a header and separator")
            continue
        n = _cells(rows[0])
        for k, row in enumerate(rows):
            if _cells(row) != n:
                problems.append(f"line {start + k + 1}: {_cells(row)} columns, header has {n}")
    return problems


def test_the_table_check_can_fail():
    good = "| a | b |\n|---|---|\n| 1 | `x|y` |\n"
    assert table_problems(good) == []
    assert table_problems(good + "| 1 | 2 | 3 |\n")  # a row too wide
    assert table_problems(good + "\n| 3 | 4 |\n")  # split by a blank line
    assert table_problems(good + "\n" + good) == []  # two tables


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_tables_are_well_formed(page):
    assert table_problems(page.read_text()) == []


@pytest.mark.parametrize(
    "page",
    [p for p in PAGES if _blocks(p.read_text(), "python")],
    ids=lambda p: p.relative_to(ROOT).as_posix(),
)
def test_python_blocks_run(page, tmp_path, monkeypatch):
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    for k, block in enumerate(_blocks(page.read_text(), "python")):
        code = compile(block, f"{page.name} block {k + 1}", "exec")
        exec(code, namespace)
