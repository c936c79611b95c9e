"""The one checked conversion of a number read from a file or an argument, and nested data.

:func:`checked_number` is what every scalar check of
:mod:`flexarm.input_checks` starts with, and what :func:`check_tree` applies to
every number of parsed data (a TOML file, a table given from Python) before
anything else sees it:

* **type**: a bool, a string (``"0.1"``), bytes, ``None``, a complex number
  or a container where a number belongs is refused by what it is (a NumPy
  scalar or 0-d array of a real kind is taken as its value);
* **integer size**: an integer is compared with the bound *before* any
  conversion, so ``10**400`` is refused by its size instead of raising
  ``OverflowError`` in ``float()`` (and one of 5000 digits, which Python cannot
  even print, is shown by its digit count, :mod:`flexarm.exceptions`);
* **finiteness**: NaN and ±inf (TOML writes them ``nan``, ``inf``; ``1e400``
  reads as inf);
* **magnitude**: at most :data:`MAX_MAGNITUDE` (1e12 in SI units, the bound of
  :mod:`flexarm.input_checks`).

**Nesting.** :func:`check_tree` also bounds the depth of nested tables and
lists at :data:`MAX_DEPTH` (16; flexarm's deepest data, a grasp point's
``xyz`` in the list of ``[object] grasp``, is 4 deep), so that data nested
thousands deep is refused by its depth instead of a ``RecursionError``
somewhere below; :func:`text_depth` measures a TOML text's bracket depth
before the parser, which recurses once per level, reads it.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from .exceptions import InvalidInputError

__all__ = ["MAX_DEPTH", "MAX_MAGNITUDE", "check_tree", "checked_number", "text_depth"]

#: Largest magnitude of any physical input in SI units (:mod:`flexarm.input_checks`).
MAX_MAGNITUDE = 1e12
#: Deepest nesting of tables and lists in data read from a file (module docstring).
MAX_DEPTH = 16


def _kind(value: Any) -> str | None:
    """Why ``value`` is not a real number (``None`` if it is one)."""
    if isinstance(value, bool | np.bool_):
        return "a boolean"
    if isinstance(value, str):
        return "text"
    if isinstance(value, bytes | bytearray):
        return "bytes"
    if value is None:
        return "nothing (None)"
    if isinstance(value, complex | np.complexfloating):
        return "a complex number"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple | set | np.ndarray):
        return "a list"
    if not isinstance(value, numbers.Real):
        return type(value).__name__
    return None


def _scalar(value: Any) -> Any:
    """A 0-d NumPy array as its item (NumPy scalars and Python numbers pass through)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.item()
    if isinstance(value, np.generic):
        return value.item()
    return value


def checked_number(
    name: str,
    value: Any,
    error=InvalidInputError,
    bound: float = MAX_MAGNITUDE,
    expected: str = "a real number",
) -> float | int:
    """``value`` as a finite real number of magnitude at most ``bound``, else raise ``error``.

    An integer stays an ``int`` (checked against ``bound`` before any
    conversion), anything else real becomes a ``float``.

    Args:
        name: The field as the user wrote it (``task.duration``, ``--mu``).
        value: What was given.
        error: An :class:`~flexarm.exceptions.InvalidInputError` class.
        bound: Largest magnitude accepted, in the field's SI unit.
        expected: What the message says was expected.
    """
    value = _scalar(value)
    kind = _kind(value)
    if kind is not None:
        raise error(name, value, expected, f"got {kind}")
    if isinstance(value, numbers.Integral):
        n = int(value)
        if abs(n) > bound:
            raise error(name, n, f"a number of magnitude at most {bound:g} (SI units)")
        return n
    x = float(value)
    if not math.isfinite(x):
        raise error(name, value, "a finite number (no NaN or inf)")
    if abs(x) > bound:
        raise error(name, value, f"a number of magnitude at most {bound:g} (SI units)")
    return x


def check_tree(
    name: str, data: Any, error=InvalidInputError, depth: int = MAX_DEPTH, _level: int = 0
) -> None:
    """Check every number of nested ``data`` (:func:`checked_number`) and its depth.

    Booleans and strings are left to the fields that take them; every
    ``int`` and ``float`` is checked, named by its path (``task.K_hp``,
    ``arm[0].q_guess.joint2``).

    Raises:
        error: a number that is not finite or too large, or data nested more
            than ``depth`` levels.
    """
    if _level > depth and isinstance(data, Mapping | list | tuple):
        raise error(name, "...", f"data nested at most {depth} deep", "tables or lists deeper")
    if isinstance(data, Mapping):
        for key, value in data.items():
            check_tree(f"{name}.{key}" if name else str(key), value, error, depth, _level + 1)
    elif isinstance(data, list | tuple):
        for i, value in enumerate(data):
            check_tree(f"{name}[{i}]", value, error, depth, _level + 1)
    elif isinstance(data, numbers.Real) and not isinstance(data, bool | np.bool_):
        checked_number(name, data, error)


#: The tokens that matter to a TOML text's nesting: strings, comments, brackets.
_TOKEN = re.compile(r'"""|\'\'\'|"|\'|#|[\[\]{}]|\n')


def text_depth(text: str) -> tuple[int, int]:
    """Deepest bracket nesting of TOML ``text`` outside strings and comments, and its line.

    A lexer of only what nests: basic and literal strings (one-line and
    multi-line, with escapes in basic ones), comments and the brackets
    ``[ ] { }``. Table headers count (``[[arm]]`` is 2 deep).
    """
    deepest, where, level, line = 0, 1, 0, 1
    pos, n = 0, len(text)
    while pos < n:
        m = _TOKEN.search(text, pos)
        if m is None:
            break
        tok, pos = m.group(), m.end()
        if tok == "\n":
            line += 1
        elif tok in ("[", "{"):
            level += 1
            if level > deepest:
                deepest, where = level, line
        elif tok in ("]", "}"):
            level = max(level - 1, 0)
        elif tok == "#":
            end = text.find("\n", pos)
            pos = n if end < 0 else end
        else:
            pos, line = _skip_string(text, pos, tok, line)
    return deepest, where


def _skip_string(text: str, pos: int, quote: str, line: int) -> tuple[int, int]:
    """Position after the string opened by ``quote`` at ``pos`` and the line it ends on."""
    escapes = quote[0] == '"'
    i = pos
    while i < len(text):
        c = text[i]
        if escapes and c == "\\":
            i += 2
            continue
        if c == "\n":
            line += 1
            if len(quote) == 1:  # an unterminated one-line string: the parser will say so
                return i + 1, line
        if text.startswith(quote, i):
            return i + len(quote), line
        i += 1
    return i, line
