"""Gain and selection arguments of the hybrid controllers (eqs. 27-29), as 12-vectors.

Each task gain (:math:`K_{zp}`, :math:`K_{hp}`, :math:`K_i`, :math:`K_{zi}`) is
diagonal: a scalar, 12 values or a diagonal 12x12 matrix; the selection matrix
:math:`S` is diagonal with 0/1 entries. Anything else raises
:class:`~flexarm.exceptions.InvalidInputError` naming the argument. The
:math:`K_{zi}` integral on the position directions is a term of the law
(:class:`PositionIntegral`, :mod:`flexarm.control.laws.terms`).
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.interface import trusted_output
from flexarm.control.laws.terms import LawSetup, TaskStep, Term
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector, check_positive

__all__ = ["LAWS", "PositionIntegral", "diag12", "law_gains", "selection_diagonal"]

#: The hybrid laws' force laws: eq. (29), and eq. (29) with the integral :math:`K_i\\xi`.
LAWS = ("paper", "integral")

_LARGEST = float(np.finfo(float).max)


def diag12(name: str, value, allow_zero=True) -> np.ndarray:
    """A gain given as a scalar, a 12-vector or a diagonal 12x12 matrix, as its diagonal ``(12,)``.

    A Python ``float`` that is finite and not negative (the experiment's own gains) is
    the same 12 entries directly; every other value takes the full conversion and checks.
    """
    if type(value) is float and 0.0 <= value <= _LARGEST:  # NaN and inf fail
        return np.full(12, value)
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
    """The diagonal of :math:`S` (12 entries, each 0 or 1) from a vector or a diagonal matrix.

    A tuple of 12 Python floats, each 0.0 or 1.0 (the experiment's own), is converted
    directly; every other value takes the full conversion and checks.
    """
    if type(value) is tuple and len(value) == 12:
        if all(type(x) is float and (x == 0.0 or x == 1.0) for x in value):
            return np.array(value, dtype=float)
    arr = np.asarray(value, dtype=float)
    if arr.shape == (12, 12):
        if np.any(arr != np.diag(np.diag(arr))):
            raise InvalidInputError("selection", arr, "a diagonal 0/1 matrix")
        arr = np.diag(arr).copy()
    if arr.shape != (12,) or not np.all((arr == 0.0) | (arr == 1.0)):
        raise InvalidInputError("selection", value, "a 0/1 diagonal (12 entries)")
    return arr.copy()


def law_gains(n_theta: int, servo_gain, selection, K_zp, K_hp, law: str, K_i) -> tuple:
    """The hybrid law's :math:`\\Lambda`, :math:`S`, :math:`K_{zp}`, :math:`K_{hp}`, :math:`K_i`, checked.

    Args:
        n_theta: Number of actuated joints.
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad], positive.
        selection: Diagonal of :math:`S` (:func:`selection_diagonal`).
        K_zp: Position gain [1/s] (:func:`diag12`).
        K_hp: Force gain [-].
        law: One of :data:`LAWS`.
        K_i: Integral gain [1/s], checked for both laws, zero unless ``"integral"``.

    Returns:
        ``(servo_gain, selection, K_zp, K_hp, K_i)`` as arrays.
    """
    gain = as_finite_vector("servo_gain", servo_gain, n_theta)
    if np.any(gain <= 0):
        raise InvalidInputError("servo_gain", gain, "positive gains [N m s/rad]")
    S = selection_diagonal(selection)
    K_zp, K_hp = diag12("K_zp", K_zp), diag12("K_hp", K_hp)
    if law not in LAWS:
        raise InvalidInputError("law", law, f"one of {LAWS}")
    # Validated for both laws (a bad K_i is a bad input even where it is unused).
    K_i = diag12("K_i", K_i)
    return gain, S, K_zp, K_hp, (K_i if law == "integral" else np.zeros(12))


class PositionIntegral(Term):
    """The :math:`K_{zi}` integral on the position-controlled directions, with anti-windup.

    .. math::

        \\zeta_{k+1} = \\mathrm{clip}(\\zeta_k + T_s S e_z,\\; \\pm\\zeta_{max}),
        \\qquad \\zeta_{max} = \\bar r / K_{zi}

    adds the task rate :math:`K_{zi}\\zeta` (at most :math:`\\bar r` =
    ``limit`` per direction) to the hybrid law's :math:`S K_{zp} e_z`, a
    ``task_rate`` term of :mod:`flexarm.control.laws.terms`; while :attr:`hold`
    is set (the QP law, at an active bound) :math:`\\zeta` is held (conditional
    integration). Inactive where :math:`S K_{zi} = 0`.

    Args:
        K_zi: The gain [1/s] (scalar, 12-vector or diagonal; 0: off).
        limit: :math:`\\bar r` [m/s, rad/s].

    Attributes:
        gain: :math:`S K_{zi}` ``(12,)`` [1/s], read-only (after setup).
        state: :math:`\\zeta` ``(12,)`` [m s, rad s].
    """

    kinds = ("task_rate",)

    def __init__(self, K_zi=0.0, limit: float = 0.05):
        self._K_zi = diag12("K_zi", K_zi)
        self.limit = check_positive("K_zi_limit", limit)
        self.state = np.zeros(12)
        self.hold = False

    def setup(self, law: LawSetup) -> None:
        selection = law.selection
        self.gain = self._K_zi * selection
        self.gain.flags.writeable = False
        self.active = bool(self.gain.any())  # fixed with the gain
        self._step = law.control_period * selection  # T_s S, formed once
        with np.errstate(divide="ignore"):
            self._max = np.where(self.gain > 0, self.limit / self.gain, 0.0)

    @property
    def step(self) -> np.ndarray:
        """:math:`T_s S` ``(12,)`` [s] (after setup)."""
        return self._step

    @property
    def bound(self) -> np.ndarray:
        """The anti-windup bound :math:`\\zeta_{max}` ``(12,)``, 0 where :math:`K_{zi} = 0` [m s, rad s]."""
        return self._max

    def reset(self) -> None:
        """:math:`\\zeta = 0`, not held."""
        self.state[:] = 0.0
        self.hold = False

    def rate(self, z_error) -> np.ndarray:
        """Integrate :math:`e_z` [m, rad] (unless held); the task rate :math:`K_{zi}\\zeta` [m/s, rad/s]."""
        if not self.hold:
            zeta = self.state + self._step * z_error
            np.clip(zeta, -self._max, self._max, out=self.state)
        return self.gain * self.state

    @trusted_output
    def task_rate(self, step: TaskStep) -> np.ndarray:
        """:meth:`rate` of the step's :math:`e_z` [m/s, rad/s]."""
        return self.rate(step.z_error)
