"""Input checks shared by the public entry points."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .exceptions import InvalidInputError

__all__ = ["as_finite_matrix", "as_finite_vector", "check_positive"]


def as_finite_vector(name: str, value: Any, size: int, error=InvalidInputError) -> np.ndarray:
    """Return ``value`` as a float vector of length ``size`` or raise ``error``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(name, value, f"a real vector of length {size}") from exc
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.shape != (size,):
        raise error(name, value, f"a vector of shape ({size},)", f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(name, value, "finite values (no NaN or inf)")
    return arr


def as_finite_matrix(name: str, value: Any, shape: tuple[int, int], error=InvalidInputError):
    """Return ``value`` as a float matrix of ``shape`` or raise ``error``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(name, value, f"a real matrix of shape {shape}") from exc
    if arr.shape != shape:
        raise error(name, value, f"a matrix of shape {shape}", f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(name, value, "finite values (no NaN or inf)")
    return arr


def check_positive(name: str, value: Any, error=InvalidInputError, allow_zero=False) -> float:
    """Return ``value`` as a float if it is finite and positive, else raise ``error``."""
    if isinstance(value, bool):
        raise error(name, value, "a real number")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise error(name, value, "a real number") from exc
    if not math.isfinite(x):
        raise error(name, value, "a finite number")
    if allow_zero:
        if x < 0.0:
            raise error(name, value, "a number >= 0")
    elif x <= 0.0:
        raise error(name, value, "a number > 0")
    return x
