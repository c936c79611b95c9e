"""A spec file's TOML: read, its top-level keys checked (``[[link]]``, ``[[joint]]``, ``[payload]``, defaults).

Shared by :func:`flexarm.spec.load_specs` (the links),
:func:`flexarm.joint_spec.load_arm_spec` (the links and the flexible joints) and
:func:`flexarm.payload.load_payload` (a ``[payload]``).
"""

from __future__ import annotations

from pathlib import Path

from .exceptions import InvalidSpecError
from .input_checks import read_text_file

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["SPEC_DEFAULT_KEYS", "read_spec_file"]

#: Top-level keys of a spec file that set a default for every link.
SPEC_DEFAULT_KEYS = ("model", "segments", "torsion")


def read_spec_file(path: str | Path) -> dict:
    """A spec file's TOML data, its top-level keys checked (``[[link]]`` or ``[[joint]]`` given).

    Raises:
        InvalidSpecError: unreadable file, invalid TOML, an unknown top-level
            key, or neither ``[[link]]`` nor ``[[joint]]`` tables.
    """
    text = read_text_file("spec file", path, "a TOML spec file", InvalidSpecError)
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidSpecError("spec file", str(path), "valid TOML", str(exc)) from exc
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
