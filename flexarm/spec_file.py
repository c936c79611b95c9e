"""A spec file's TOML: read, its top-level keys checked (``[[link]]``, ``[[joint]]``, ``[payload]``, defaults).

Shared by :func:`flexarm.spec.load_specs` (the links),
:func:`flexarm.joint_spec.load_arm_spec` (the links and the flexible joints) and
:func:`flexarm.payload.load_payload` (a ``[payload]``).
"""

from __future__ import annotations

from pathlib import Path

from .exceptions import InvalidSpecError
from .input_files import field_error
from .toml_file import read_toml

__all__ = ["SPEC_DEFAULT_KEYS", "read_spec_file"]

#: Top-level keys of a spec file that set a default for every link.
SPEC_DEFAULT_KEYS = ("model", "segments", "torsion")


def read_spec_file(path: str | Path) -> dict:
    """A spec file's TOML data, its top-level keys checked (``[[link]]`` or ``[[joint]]`` given).

    Raises:
        InvalidSpecError: unreadable file (not a regular file, too large),
            invalid or too deeply nested TOML, a number not finite or beyond
            1e12 (:mod:`flexarm.toml_file`), an unknown top-level
            key, or neither ``[[link]]`` nor ``[[joint]]`` tables.
    """
    fail = field_error("spec file", path, "a TOML spec file", InvalidSpecError)
    data = read_toml(path, fail, InvalidSpecError)  # a regular file, numbers and depth checked
    unknown = sorted(set(data) - {"link", "joint", "payload", *SPEC_DEFAULT_KEYS})
    if unknown:
        raise InvalidSpecError(
            unknown[0],
            data[unknown[0]],
            "only model, segments, torsion, [[link]], [[joint]] and [payload] tables at top level",
        )
    if "link" not in data and "joint" not in data:
        raise InvalidSpecError("link", None, "one or more [[link]] (or [[joint]]) tables")
    return data
