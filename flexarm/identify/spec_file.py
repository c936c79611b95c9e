"""Write a spec file (the format :func:`flexarm.spec.load_specs` reads): a calibration's output.

:func:`spec_text` writes one ``[[link]]`` table per link with every field that
is set (floats with ``repr``, so that reading the file back gives the same
numbers bit for bit) and a ``[payload]`` table when there is a payload of
non-zero mass; the file is ready for ``flexarm make-flexible`` and an
``[[arm]] spec = ...`` of a configuration.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

from ..input_checks import check_output_file
from ..payload import Payload
from ..spec import FlexibleLinkSpec

__all__ = ["spec_text", "write_spec"]

#: The fields written, in this order (the others are derived or defaults).
_ORDER = (
    "link", "length", "EI_y", "EI_z", "GJ", "mass", "axes", "damping_ratio", "tip", "model",
    "segments", "diameter", "density", "mass_per_length", "torsion",
)  # fmt: skip


def spec_text(
    specs: Sequence[FlexibleLinkSpec], payload: Payload | None = None, header: str = ""
) -> str:
    """The TOML text of a spec file (module docstring).

    Args:
        specs: The links.
        payload: A payload (written when its mass is > 0).
        header: Comment lines for the top of the file (without ``#``).
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    defaults = {f.name: f.default for f in dataclasses.fields(FlexibleLinkSpec)}
    for spec in specs:
        lines += ["", "[[link]]"]
        for name in _ORDER:
            value = getattr(spec, name)
            if value is None or (
                name not in ("link", "length", "EI_y") and value == defaults[name]
            ):
                continue
            lines.append(f"{name} = {_toml(value)}")
    if payload is not None and payload.mass > 0:
        lines += ["", "[payload]", f"frame = {_toml(payload.frame)}",
                  f"position = {_toml(payload.position)}", f"mass = {_toml(payload.mass)}"]  # fmt: skip
    return "\n".join(lines).lstrip("\n") + "\n"


def write_spec(path, specs, payload: Payload | None = None, header: str = "") -> Path:
    """Write :func:`spec_text` to ``path`` (checked first: nothing is written on error)."""
    target = check_output_file("output", path)
    target.write_text(spec_text(specs, payload, header))
    return target


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"a spec value must be finite, got {value!r}")
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml(v) for v in value) + "]"
