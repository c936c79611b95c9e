"""Gain and selection arguments of the hybrid controllers (eqs. 27-29), as 12-vectors.

Each task gain (:math:`K_{zp}`, :math:`K_{hp}`, :math:`K_i`, :math:`K_{zi}`) is
diagonal: a scalar, 12 values or a diagonal 12x12 matrix; the selection matrix
:math:`S` is diagonal with 0/1 entries. Anything else raises
:class:`~flexarm.exceptions.InvalidInputError` naming the argument.
"""

from __future__ import annotations

import numpy as np

from flexarm.exceptions import InvalidInputError

__all__ = ["diag12", "selection_diagonal"]


def diag12(name: str, value, allow_zero=True) -> np.ndarray:
    """A gain given as a scalar, a 12-vector or a diagonal 12x12 matrix, as its diagonal ``(12,)``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(12, float(arr))
    elif arr.shape == (12, 12):
        if np.any(arr != np.diag(np.diag(arr))):
            raise InvalidInputError(name, arr, "a diagonal 12x12 matrix")
        arr = np.diag(arr).copy()
    if arr.shape != (12,):
        raise InvalidInputError(
            name, value, "a scalar, a (12,) vector or a diagonal (12, 12) matrix"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidInputError(name, arr, "finite non-negative gains")
    return arr.copy()  # the controller's own (it freezes it)


def selection_diagonal(value) -> np.ndarray:
    """The diagonal of :math:`S` (12 entries, each 0 or 1) from a vector or a diagonal matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == (12, 12):
        if np.any(arr != np.diag(np.diag(arr))):
            raise InvalidInputError("selection", arr, "a diagonal 0/1 matrix")
        arr = np.diag(arr).copy()
    if arr.shape != (12,) or not np.all((arr == 0.0) | (arr == 1.0)):
        raise InvalidInputError("selection", value, "a 0/1 diagonal (12 entries)")
    return arr.copy()
