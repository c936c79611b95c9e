"""Measured modes of one arm: the file ``flexarm identify --measured`` reads.

A tap test (or the free decay of a strain gauge) with the joints locked gives,
at each of a few postures, the arm's first natural frequencies and, where
measured, their damping ratios and what kind of motion each is::

    # Modes of one arm measured with its joints locked (tap test).
    [[posture]]
    name = "straight"
    joints = { joint2 = 0.0, joint4 = 0.0, joint6 = 0.0 }   # [rad]; joints not named stay at 0
    [[posture.mode]]
    frequency = 6.123        # [Hz]
    damping = 0.021          # damping ratio [-], optional
    character = "in-plane"   # optional: in-plane | out-of-plane | twist | joint

:func:`load_measured` reads such a file, :func:`parse_measured` the same data
as a mapping; both return a frozen :class:`MeasuredModes`. Every bad value is an
:class:`~flexarm.exceptions.InvalidInputError` naming its place in the file
(``posture[1].mode[0].frequency``). Whether the joints named exist is checked
against the arm's model (:func:`check_postures`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InvalidInputError
from ..input_checks import MAX_MAGNITUDE, read_text_file

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "CHARACTERS",
    "MAX_FREQUENCY",
    "MeasuredMode",
    "MeasuredModes",
    "MeasuredPosture",
    "check_postures",
    "load_measured",
    "parse_measured",
]

#: The characters a measured mode may name (:mod:`flexarm.mode_character`'s kinds).
CHARACTERS = ("in-plane", "out-of-plane", "twist", "joint")
#: Highest frequency a measured mode may have [Hz] (a tap test of an arm stays far below).
MAX_FREQUENCY = 1e5
_POSTURE_KEYS = ("name", "joints", "mode")
_MODE_KEYS = ("frequency", "damping", "character")


@dataclass(frozen=True)
class MeasuredMode:
    """One measured mode.

    Attributes:
        frequency: Natural frequency [Hz], > 0.
        damping: Damping ratio [-] in [0, 1), or ``None`` (not measured).
        character: One of :data:`CHARACTERS`, or ``None`` (not classified).
    """

    frequency: float
    damping: float | None = None
    character: str | None = None


@dataclass(frozen=True)
class MeasuredPosture:
    """The modes measured at one posture, joints locked.

    Attributes:
        name: The posture's name (for the report).
        joints: URDF joint names to angles [rad] (or positions [m]); the others at 0.
        modes: The measured modes, in increasing frequency.
    """

    name: str
    joints: Mapping[str, float]
    modes: tuple[MeasuredMode, ...]


@dataclass(frozen=True)
class MeasuredModes:
    """Everything a measured-modes file holds.

    Attributes:
        postures: The postures, in file order.
        source: The file it was read from (``None`` for a mapping).
    """

    postures: tuple[MeasuredPosture, ...]
    source: Path | None = None

    @property
    def n_frequencies(self) -> int:
        """How many frequencies were measured (all postures)."""
        return sum(len(p.modes) for p in self.postures)

    @property
    def n_dampings(self) -> int:
        """How many damping ratios were measured (all postures)."""
        return sum(m.damping is not None for p in self.postures for m in p.modes)


def load_measured(path: str | Path) -> MeasuredModes:
    """Read a measured-modes file (see the module docstring).

    Raises:
        InvalidInputError: unreadable file or invalid TOML (field ``measured``), or
            any error of :func:`parse_measured`.
    """
    text = read_text_file("measured", path, "a TOML file of measured modes")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("measured", str(path), "valid TOML", str(exc)) from exc
    return parse_measured(data, Path(path))


def parse_measured(data: Mapping, source: Path | None = None) -> MeasuredModes:
    """The :class:`MeasuredModes` of parsed TOML.

    Raises:
        InvalidInputError: an unknown key, a missing value, a negative or non-finite
            frequency, a damping ratio outside [0, 1), an unknown character, a
            posture without modes, or no posture; named by its place in the file.
    """
    if not isinstance(data, Mapping):
        raise InvalidInputError("measured", data, "a table with [[posture]] tables")
    unknown = sorted(set(data) - {"posture"})
    if unknown:
        raise InvalidInputError(unknown[0], data[unknown[0]], "only [[posture]] tables")
    postures = data.get("posture")
    if not isinstance(postures, list) or not postures:
        raise InvalidInputError("posture", postures, "one or more [[posture]] tables")
    parsed = tuple(_posture(p, f"posture[{i}]") for i, p in enumerate(postures))
    names = [p.name for p in parsed]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InvalidInputError("posture.name", dup[0], "each posture named once")
    return MeasuredModes(parsed, source)


def check_postures(measured: MeasuredModes, joint_names) -> None:
    """Raise if a posture names a joint that the arm's model lacks.

    Args:
        measured: The measured modes.
        joint_names: The joints a posture may name (the arm's actuated joints).
    """
    known = set(joint_names)
    for i, posture in enumerate(measured.postures):
        for name in posture.joints:
            if name not in known:
                raise InvalidInputError(
                    f"posture[{i}].joints.{name}",
                    name,
                    f"a joint of the arm's URDF (one of {', '.join(sorted(known))})",
                )


def _posture(data, field: str) -> MeasuredPosture:
    if not isinstance(data, Mapping):
        raise InvalidInputError(field, data, "a [[posture]] table")
    unknown = sorted(set(data) - set(_POSTURE_KEYS))
    if unknown:
        raise InvalidInputError(
            f"{field}.{unknown[0]}", data[unknown[0]], f"one of {', '.join(_POSTURE_KEYS)}"
        )
    name = data.get("name", field)
    if not isinstance(name, str) or not name:
        raise InvalidInputError(f"{field}.name", name, "a non-empty string")
    joints = data.get("joints", {})
    if not isinstance(joints, Mapping):
        raise InvalidInputError(f"{field}.joints", joints, "a table of joint angles [rad]")
    angles = {
        str(k): _number(v, f"{field}.joints.{k}", "an angle [rad]") for k, v in joints.items()
    }
    modes = data.get("mode")
    if not isinstance(modes, list) or not modes:
        raise InvalidInputError(f"{field}.mode", modes, "one or more [[posture.mode]] tables")
    parsed = tuple(_mode(m, f"{field}.mode[{j}]") for j, m in enumerate(modes))
    ordered = tuple(sorted(parsed, key=lambda m: m.frequency))
    return MeasuredPosture(name, angles, ordered)


def _mode(data, field: str) -> MeasuredMode:
    if not isinstance(data, Mapping):
        raise InvalidInputError(field, data, "a [[posture.mode]] table")
    unknown = sorted(set(data) - set(_MODE_KEYS))
    if unknown:
        raise InvalidInputError(
            f"{field}.{unknown[0]}", data[unknown[0]], f"one of {', '.join(_MODE_KEYS)}"
        )
    if "frequency" not in data:
        raise InvalidInputError(f"{field}.frequency", None, "a value (key missing)")
    f = _number(data["frequency"], f"{field}.frequency", "a frequency > 0 [Hz]")
    if not 0.0 < f <= MAX_FREQUENCY:
        raise InvalidInputError(
            f"{field}.frequency", data["frequency"], f"a frequency in (0, {MAX_FREQUENCY:g}] [Hz]"
        )
    zeta = data.get("damping")
    if zeta is not None:
        zeta = _number(zeta, f"{field}.damping", "a damping ratio in [0, 1) [-]")
        if not 0.0 <= zeta < 1.0:
            raise InvalidInputError(
                f"{field}.damping", data["damping"], "a damping ratio in [0, 1) [-]"
            )
    character = data.get("character")
    if character is not None and character not in CHARACTERS:
        raise InvalidInputError(f"{field}.character", character, f"one of {', '.join(CHARACTERS)}")
    return MeasuredMode(f, zeta, character)


def _number(value, field: str, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInputError(field, value, expected)
    x = float(value) if not isinstance(value, int) or abs(value) < 2**63 else math.inf
    if not np.isfinite(x) or abs(x) > MAX_MAGNITUDE:
        raise InvalidInputError(field, value, f"{expected}, finite")
    return x
