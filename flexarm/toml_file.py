"""A TOML file read for flexarm: opened as a regular file, its nesting and numbers checked.

:func:`read_toml` is how a spec file (:func:`flexarm.spec.load_specs`) and a
pair configuration (:func:`flexarm.control.config.loader.load_config`) are
read, in this order:

1. :func:`flexarm.input_files.read_text`: a regular file of at most 16 MiB,
   UTF-8 with or without a byte-order mark;
2. :func:`flexarm.input_numbers.text_depth`: brackets nested at most
   :data:`~flexarm.input_numbers.MAX_DEPTH` deep, before Python's TOML parser
   (which recurses once per level) reads them;
3. the parser; its own errors, and an integer of more than 4300 digits
   (Python's limit of integer text), are the file's error;
4. :func:`flexarm.input_numbers.check_tree`: every number finite and at most
   1e12 in magnitude, named by its path in the file (``task.duration``).
"""

from __future__ import annotations

from typing import Any

from .exceptions import InvalidInputError
from .input_files import FILE_LIMITS, Fail, read_text
from .input_numbers import MAX_DEPTH, check_tree, text_depth

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["parse_toml", "read_toml"]


def parse_toml(text: str, fail: Fail, error=InvalidInputError) -> dict:
    """Parse TOML ``text`` (steps 2-4 of the module docstring).

    Args:
        text: The TOML text.
        fail: Builds the file's error from ``(problem, expected)``.
        error: The class of a value's error (named by its path in the file).
    """
    depth, line = text_depth(text)
    if depth > MAX_DEPTH:
        raise fail(
            f"brackets nested {depth} deep at line {line}",
            f"TOML nested at most {MAX_DEPTH} deep",
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise fail(str(exc), "valid TOML") from exc
    except (ValueError, RecursionError) as exc:  # an integer of > 4300 digits, say
        raise fail(f"{type(exc).__name__}: {exc}", "valid TOML") from exc
    check_tree("", data, error)
    return data


def read_toml(path: Any, fail: Fail, error=InvalidInputError) -> dict:
    """The checked data of the TOML file ``path`` (module docstring)."""
    return parse_toml(read_text(path, fail, FILE_LIMITS["toml"]), fail, error)
