"""Checks of a law's options and limits that, unchecked, hung a run or made it nonsense.

* :func:`check_law_keywords`: a keyword a law does not take is named, with
  where it belongs (``QPHybridController(position_gain=0.1)``: an argument of
  the limits, ``limits=default_limits(position_gain=0.1)``), instead of
  Python's ``TypeError``;
* :func:`check_joint_limits`: :class:`~flexarm.control.laws.interface.JointLimits`
  ordered (``lower <= upper``), not NaN, velocity and effort limits not negative
  (swapped or negative limits gave the QP an empty box on every sample);
* :func:`check_position_margin`: a position margin that leaves each bounded
  joint a range (``position_margin = 10`` rad emptied the box of every joint:
  the law drove the joints out of their limits at the largest rate it could);
* :func:`check_finite_angles`: the QP's bounds from a NaN joint angle were NaN.
"""

from __future__ import annotations

import inspect

import numpy as np

from flexarm.exceptions import InvalidInputError

__all__ = [
    "LIMIT_OPTIONS",
    "check_finite_angles",
    "check_joint_limits",
    "check_law_keywords",
    "check_position_margin",
]

#: Options of the QP law's limits (:func:`~flexarm.control.laws.limits.default_limits`).
LIMIT_OPTIONS = ("velocity_margin", "position_margin", "position_gain", "effort_limits")


def check_law_keywords(cls, kwargs: dict) -> None:
    """Refuse a keyword that ``cls`` (a hybrid law) and its bases do not take, naming it."""
    known = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is not None:
            known |= set(inspect.signature(init).parameters) - {"self", "args", "kwargs"}
    for key in sorted(set(kwargs) - known):
        hint = (
            f"an argument of the limits: limits=default_limits({key}=...) (or the [qp] table)"
            if key in LIMIT_OPTIONS
            else f"a keyword of {cls.__name__} ({', '.join(sorted(known))})"
        )
        raise InvalidInputError(key, kwargs[key], hint)


def check_joint_limits(limits) -> None:
    """Refuse limits out of order, NaN, or negative (fields ``limits.lower`` ... by joint)."""
    names = limits.names
    lower, upper = np.asarray(limits.lower, float), np.asarray(limits.upper, float)
    for field, arr in (("lower", lower), ("upper", upper), ("velocity", limits.velocity)):
        bad = np.flatnonzero(np.isnan(np.asarray(arr, float)))
        if bad.size:
            raise InvalidInputError(f"limits.{field}", arr, "numbers (inf: none), no NaN")
    swapped = np.flatnonzero(lower > upper)
    if swapped.size:
        j = int(swapped[0])
        raise InvalidInputError(
            "limits.lower",
            float(lower[j]),
            f"at most the upper limit {upper[j]:g} of joint {names[j]!r} (swapped?)",
        )
    for field in ("velocity", "effort"):
        arr = np.asarray(getattr(limits, field), float)
        neg = np.flatnonzero(~(arr >= 0))
        if neg.size:
            j = int(neg[0])
            raise InvalidInputError(
                f"limits.{field}", float(arr[j]), f"a limit >= 0 of joint {names[j]!r} (inf: none)"
            )


def check_position_margin(margin: float, limits) -> None:
    """Refuse a margin that leaves a bounded joint no range (field ``position_margin``)."""
    span = np.asarray(limits.upper, float) - np.asarray(limits.lower, float)
    bounded = np.isfinite(span)
    if not bounded.any():
        return
    j = int(np.argmin(np.where(bounded, span, np.inf)))
    if 2.0 * margin >= span[j]:
        raise InvalidInputError(
            "position_margin",
            margin,
            f"a margin below half of each joint's range (joint {limits.names[j]!r} spans "
            f"{span[j]:.4g} rad or m: at most {0.5 * span[j]:.4g})",
            "with it the joint's bounds cross: the QP box is empty at every sample",
        )


def check_finite_angles(theta) -> None:
    """Refuse NaN or infinite joint angles before the bounds are formed from them."""
    if not np.all(np.isfinite(theta)):
        raise InvalidInputError("theta", theta, "finite joint angles [rad or m]")
