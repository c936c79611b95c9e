"""Reading the values of a configuration's tables, each named by its path in the file.

Generic readers shared by every section of :mod:`flexarm.control.config.loader`:
a table with only its own keys (:func:`table`), vectors, poses, joint maps and
fractions, file paths (:func:`resolve_path`: relative to the file,
``example-robot-data:...`` or ``flexarm:...``) and hand frames
(:func:`check_hand_frame`). Every bad value raises
:class:`~flexarm.exceptions.InvalidInputError` naming its field (``arm[1].hand``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.control.config.schema import ERD_PREFIX, POSE_KEYS
from flexarm.exceptions import InvalidInputError
from flexarm.package_files import PACKAGE_PREFIX, package_file

__all__ = ["check_hand_frame", "fraction", "joint_map", "pose", "resolve_path", "table", "vector"]


def check_hand_frame(model: pin.Model, prefix: str, hand: str, field: str) -> None:
    """Raise naming ``field`` (``arm[0].hand``) if arm ``prefix`` has no frame ``hand``.

    The message lists the closest frame names of that arm (as written in its
    URDF, without the prefix) and, if few, all of them.
    """
    import difflib

    names = sorted({f.name[len(prefix) :] for f in model.frames if f.name.startswith(prefix)})
    if hand in names:
        return
    close = difflib.get_close_matches(hand, names, n=5, cutoff=0.5)
    hint = f"did you mean {', '.join(repr(c) for c in close)}? " if close else ""
    listed = ", ".join(names) if len(names) <= 40 else ", ".join(names[:40]) + ", ..."
    raise InvalidInputError(
        field, hand, "a link or frame name of the arm's URDF", hint + f"frames: {listed}"
    )


def resolve_path(value, base_dir: Path, field: str) -> Path:
    """A file path of the configuration: relative to ``base_dir``, ``example-robot-data:...`` or ``flexarm:...``."""
    if not isinstance(value, str) or not value:
        raise InvalidInputError(field, value, "a file path (string)")
    if value.startswith(PACKAGE_PREFIX):
        return package_file(value, field)
    if value.startswith(ERD_PREFIX):
        import cmeel

        root = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share"
        path = root / "example-robot-data" / "robots" / value[len(ERD_PREFIX) :]
    else:
        path = Path(value)
        if not path.is_absolute():
            path = (base_dir / path).resolve()
    if path.is_dir():
        raise InvalidInputError(field, value, "a file, not a folder", str(path))
    if not path.is_file():
        raise InvalidInputError(field, value, "an existing file", f"not found: {path}")
    return path


def table(data, field: str, keys, required=()) -> dict:
    """``data`` as a dict with only ``keys`` and every ``required`` key (``field``: its name)."""
    if not isinstance(data, Mapping):
        raise InvalidInputError(field, data, "a table")
    unknown = sorted(set(data) - set(keys))
    if unknown:
        name = f"{field}.{unknown[0]}" if field else unknown[0]
        raise InvalidInputError(name, data[unknown[0]], f"a known key (one of {', '.join(keys)})")
    for key in required:
        if key not in data:
            name = f"{field}.{key}" if field else key
            raise InvalidInputError(name, None, "a value (key missing)")
    return dict(data)


def vector(value, field: str, size: int) -> tuple[float, ...]:
    """``size`` finite numbers."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(field, value, f"{size} numbers") from exc
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, value, f"{size} finite numbers")
    return tuple(float(x) for x in arr)


def pose(data, field: str) -> pin.SE3:
    """A ``{xyz = [m], rpy = [rad]}`` table as a placement (``rpy`` optional)."""
    d = table(data, field, POSE_KEYS, ("xyz",))
    xyz = np.array(vector(d["xyz"], f"{field}.xyz", 3))
    if "rpy" not in d:
        return pin.SE3(np.eye(3), xyz)
    rpy = vector(d["rpy"], f"{field}.rpy", 3)
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def joint_map(data, field: str) -> dict[str, float]:
    """A table of joint names to numbers [rad or m]."""
    d = table(data, field, tuple(data) if isinstance(data, Mapping) else ())
    out = {}
    for name, value in d.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(f"{field}.{name}", value, "a number [rad or m]")
        out[str(name)] = float(value)
    return out


def fraction(value, field: str) -> float:
    """A number in (0, 1] [-]."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 < value <= 1.0:
        raise InvalidInputError(field, value, "a fraction in (0, 1] [-]")
    return float(value)
