"""Input checks shared by the public entry points (flexarm's one input boundary).

Every check raises an :class:`~flexarm.exceptions.InvalidInputError` (or the
subclass passed as ``error``) naming the field as the caller wrote it, the
value received and what was expected. Besides types and finiteness, the
checks bound magnitudes: a value beyond :data:`MAX_MAGNITUDE` in SI units
(1e12: a force of a million tonnes, a length of a billion kilometres) is
refused before it reaches NumPy, Pinocchio or ProxSuite, where it would
overflow (``length**3``) or make the solver fail far from its cause.

File helpers read text files as UTF-8 and check output paths, so that a
missing folder, a folder given where a file is expected, or undecodable bytes
end as one clear error naming the command-line option or argument.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import InvalidInputError
from .input_files import FILE_LIMITS, field_error, read_text
from .input_numbers import MAX_MAGNITUDE, checked_number

__all__ = [
    "MAX_GRAVITY",
    "MAX_MAGNITUDE",
    "as_finite_matrix",
    "as_finite_vector",
    "check_gravity",
    "check_integer",
    "check_output_dir",
    "check_output_file",
    "check_positive",
    "check_real",
    "guard_keywords",
    "read_text_file",
]

#: Largest gravity accepted [m/s^2]: ten times the Earth's (:func:`check_gravity`).
MAX_GRAVITY = 100.0
#: Largest integer :func:`check_integer` converts (2^53: every integer a float holds exactly).
_INTEGER_BOUND = 2.0**53


def _holds_bool(value: Any, ndim: int) -> bool:
    """Whether the nested lists ``value`` (``ndim`` deep) hold a bool (NumPy takes it as 0 or 1)."""
    if ndim == 0 or not isinstance(value, list | tuple):
        return isinstance(value, bool | np.bool_)
    return any(_holds_bool(v, ndim - 1) for v in value)


def _real_array(name: str, value: Any, expected: str, error) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value  # the common case, checked by shape and magnitude only
    if isinstance(value, str | bytes) or value is None:
        raise error(name, value, expected)
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, RecursionError) as exc:
        raise error(name, value, expected) from exc
    if raw.dtype == object or raw.dtype.kind not in "iuf":
        kind = {"c": "complex", "b": "boolean"}.get(raw.dtype.kind, "non-numeric")
        raise error(name, value, expected, f"got {kind} values")
    if not isinstance(value, np.ndarray) and _holds_bool(value, raw.ndim):
        raise error(name, value, expected, "got boolean values")
    return raw.astype(float)


def _check_magnitude(name: str, value: Any, arr: np.ndarray, bound: float, error) -> None:
    if arr.size == 0 or float(np.max(np.abs(arr))) <= bound:  # NaN compares False
        return
    if not np.all(np.isfinite(arr)):
        raise error(name, value, "finite values (no NaN or inf)")
    raise error(name, value, f"values of magnitude at most {bound:g} (SI units)")


def as_finite_vector(
    name: str, value: Any, size: int, error=InvalidInputError, bound: float = MAX_MAGNITUDE
) -> np.ndarray:
    """Return ``value`` as a real float vector of length ``size`` or raise ``error``.

    A column or row vector (``(size, 1)``, ``(1, size)``) is flattened; any
    other 2-D shape, complex, non-numeric, non-finite or huge (``> bound``)
    values are refused.
    """
    expected = f"a real vector of length {size}"
    arr = _real_array(name, value, expected, error)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.shape != (size,):
        raise error(name, value, f"a vector of shape ({size},)", f"got shape {arr.shape}")
    _check_magnitude(name, value, arr, bound, error)
    return arr


def as_finite_matrix(
    name: str, value: Any, shape: tuple[int, int], error=InvalidInputError, bound=MAX_MAGNITUDE
):
    """Return ``value`` as a real float matrix of ``shape`` or raise ``error``."""
    arr = _real_array(name, value, f"a real matrix of shape {shape}", error)
    if arr.shape != shape:
        raise error(name, value, f"a matrix of shape {shape}", f"got shape {arr.shape}")
    _check_magnitude(name, value, arr, bound, error)
    return arr


def check_real(
    name: str,
    value: Any,
    error=InvalidInputError,
    low: float | None = None,
    high: float | None = None,
    unit: str = "",
) -> float:
    """Return ``value`` as a finite float in ``[low, high]`` (default ``±MAX_MAGNITUDE``).

    Booleans and strings (``"6"``) are refused: a number must be written as one
    (:func:`flexarm.input_numbers.checked_number` first).
    """
    x = float(
        checked_number(name, value, error, expected=f"a real number{unit and ' [' + unit + ']'}")
    )
    lo = -MAX_MAGNITUDE if low is None else low
    hi = MAX_MAGNITUDE if high is None else high
    if not lo <= x <= hi:
        raise error(name, value, f"a number in [{lo:g}, {hi:g}]{unit and ' ' + unit}")
    return x


def check_positive(
    name: str, value: Any, error=InvalidInputError, allow_zero=False, high: float | None = None
) -> float:
    """Return ``value`` as a float if it is finite, positive and at most ``high``, else raise.

    ``high`` defaults to :data:`MAX_MAGNITUDE`. A Python ``float`` or ``int`` (not a
    subclass: no ``bool``, no NumPy scalar) in range is answered directly,
    ``float(value)`` (a run checks a dozen settings; the full check costs ~8 us each);
    anything else takes :func:`_checked_positive` and its error.
    """
    hi = MAX_MAGNITUDE if high is None else high
    kind = type(value)
    if (kind is float or kind is int) and (0 <= value if allow_zero else 0 < value):
        if value <= hi:  # an int compared exactly, before any conversion
            return float(value)
    return _checked_positive(name, value, error, allow_zero, hi)


def _checked_positive(name: str, value: Any, error, allow_zero: bool, hi: float) -> float:
    """:func:`check_positive` the full way: :func:`checked_number`, then the sign and ``hi``."""
    x = float(checked_number(name, value, error, bound=max(hi, MAX_MAGNITUDE)))
    if allow_zero:
        if x < 0.0:
            raise error(name, value, "a number >= 0")
    elif x <= 0.0:
        raise error(name, value, "a number > 0")
    if x > hi:
        raise error(name, value, f"a number at most {hi:g}")
    return x


def check_integer(
    name: str, value: Any, low: int = 0, high: int | None = None, error=InvalidInputError
) -> int:
    """Return ``value`` as an int in ``[low, high]``; a float is accepted only if whole."""
    bad = f"an integer >= {low}" + ("" if high is None else f" and <= {high}")
    x = checked_number(name, value, error, bound=_INTEGER_BOUND, expected=bad)
    if isinstance(x, float):
        if x != int(x):
            raise error(name, value, bad)
        x = int(x)
    if x < low or (high is not None and x > high):
        raise error(name, value, bad)
    return x


def read_text_file(
    name: str, path: Any, what: str, error=InvalidInputError, limit: int = FILE_LIMITS["toml"]
) -> str:
    """The UTF-8 text of the regular file ``path``; any failure raises ``error`` naming ``name``.

    The file is opened by :func:`flexarm.input_files.read_text`: a regular
    file (never a FIFO or a device), at most ``limit`` bytes, a byte-order
    mark dropped.

    Args:
        name: The field or option as the user wrote it (``config``, ``--spec``).
        path: The file.
        what: What the file should be, for the message (``"a TOML file"``).
        limit: Largest size accepted [B].
    """
    return read_text(path, field_error(name, path, what, error), limit)


def check_output_file(name: str, path: Any, error=InvalidInputError) -> Path:
    """``path`` as a :class:`Path` to a file that can be written, else raise naming ``name``.

    The folder must exist and be writable; ``path`` must not be a folder.
    """
    if not isinstance(path, str | os.PathLike) or not str(path):
        raise error(name, path, "a file path")
    p = Path(path)
    if p.is_dir():
        raise error(name, str(p), "a file path, not a folder")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise error(name, str(p), "a file in an existing folder", f"no folder {str(parent)!r}")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise error(name, str(p), "a writable file", "permission denied")
    return p


def check_output_dir(name: str, path: Any, error=InvalidInputError) -> Path:
    """Create the output folder ``path`` (with parents) or raise naming ``name``."""
    if not isinstance(path, str | os.PathLike) or not str(path):
        raise error(name, path, "a folder path")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise error(name, str(p), "a folder, not an existing file")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise error(name, str(p), "a folder that can be created", exc.strerror or str(exc)) from exc
    if not os.access(p, os.W_OK | os.X_OK):
        raise error(name, str(p), "a writable folder", "permission denied")
    return p


def guard_keywords(cls=None, *, error=InvalidInputError):
    """Wrap the dataclass ``__init__`` of ``cls``: unknown keywords raise ``error``, not ``TypeError``.

    ``FlexibleLinkSpec(colour="red")`` names ``colour`` and lists the fields;
    too many positional values are named too. Used as ``@guard_keywords`` or
    ``@guard_keywords(error=InvalidSpecError)``.
    """
    if cls is None:
        return functools.partial(guard_keywords, error=error)
    init = cls.__init__
    names = tuple(f.name for f in dataclasses.fields(cls))

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise error(
                unknown[0], kwargs[unknown[0]], f"a field of {cls.__name__} ({', '.join(names)})"
            )
        if len(args) > len(names):
            raise error(
                cls.__name__, args, f"at most {len(names)} positional values ({', '.join(names)})"
            )
        init(self, *args, **kwargs)

    cls.__init__ = __init__
    return cls


def check_gravity(name: str, value: Any, error=InvalidInputError) -> np.ndarray:
    """A gravity vector ``(3,)`` [m/s^2] of magnitude at most :data:`MAX_GRAVITY`.

    Ten times the Earth's (Jupiter's surface gravity is 24.8 m/s^2): the link
    models are linear beams, and 1e9 m/s^2 bent ADAM's links by 212 km.
    """
    g = as_finite_vector(name, value, 3, error)
    norm = float(np.linalg.norm(g))
    if norm > MAX_GRAVITY:
        raise error(
            name,
            value,
            f"a gravity of magnitude at most {MAX_GRAVITY:g} m/s^2 (10 g; the Earth's is 9.81)",
            f"got |g| = {norm:.4g} m/s^2: the link models are linear beams for small deflections",
        )
    return g
