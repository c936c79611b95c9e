"""Field checks of :class:`~flexarm.control.scenario.run.Experiment`, where its values enter.

:func:`check_experiment` runs in ``Experiment.__post_init__``: every field is
checked for its type, finiteness, sign and magnitude, and the run's length
against the sample rate, naming the field (``duration``, ``baumgarte_beta``).
A configuration file prefixes the names with its table (``task.duration``,
:func:`prefixed`). :func:`guard_keywords` makes ``Experiment(foo=1)`` an
:class:`~flexarm.exceptions.InvalidInputError` listing the known fields
instead of Python's ``TypeError``.

Magnitude bounds (flexarm's, not the paper's; the paper's values are far
inside them): gains and forces at most :data:`~flexarm.input_checks.MAX_MAGNITUDE`
in SI units; the physics step at least :data:`MIN_STEP` (1 µs); the
Baumgarte gain in ``[0, 2]`` (the closure error of a step is multiplied by
:math:`1 - \beta`, which diverges beyond 2).
"""

from __future__ import annotations

import numpy as np

from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector, check_positive, check_real, guard_keywords

__all__ = ["MAX_MOTION_TO_RUN", "MIN_STEP", "check_experiment", "guard_keywords", "prefixed"]

#: Smallest physics step and control period [s].
MIN_STEP = 1e-6
#: Longest motion, as a multiple of the run's duration [-]: the quintic reaches
#: ``10 x^3`` of its distance at ``x = t/T`` of its time, 1e-8 at ``x = 1e-3``.
MAX_MOTION_TO_RUN = 1000.0

_NONNEGATIVE = ("K_zp", "K_hp", "K_i", "K_zi", "rest_time")
_POSITIVE = (
    "control_period",
    "physics_step",
    "duration",
    "motion_duration",
    "K_zi_limit",
    "rest_tolerance",
)


def _wrench_part(name: str, value):
    if isinstance(value, bool | str | bytes) or value is None:
        raise InvalidInputError(name, value, "a number or three components [N or N m]")
    if np.ndim(value) == 0:
        return check_real(name, value)
    return tuple(float(x) for x in as_finite_vector(name, value, 3))


def check_experiment(exp) -> dict:
    """The validated (normalised) field values of ``exp``; raise naming the first bad one."""
    out = {}
    for name in _NONNEGATIVE:
        out[name] = check_positive(name, getattr(exp, name), allow_zero=True)
    for name in _POSITIVE:
        out[name] = check_positive(name, getattr(exp, name))
    for name in ("control_period", "physics_step"):
        if out[name] < MIN_STEP:
            raise InvalidInputError(name, out[name], f"a time step >= {MIN_STEP:g} s")
    if out["duration"] < out["control_period"]:
        raise InvalidInputError(
            "duration", out["duration"], f">= control_period = {out['control_period']:g} s"
        )
    if out["motion_duration"] > MAX_MOTION_TO_RUN * out["duration"]:
        raise InvalidInputError(
            "motion_duration",
            out["motion_duration"],
            f"at most {MAX_MOTION_TO_RUN:g} x duration = {MAX_MOTION_TO_RUN * out['duration']:g} s",
            "a slower quintic covers less than 1e-8 of motion_distance within the run",
        )
    out["motion_distance"] = check_real("motion_distance", exp.motion_distance)
    out["baumgarte_beta"] = check_real("baumgarte_beta", exp.baumgarte_beta, low=0.0, high=2.0)
    for name in ("internal_force", "internal_moment"):
        out[name] = _wrench_part(name, getattr(exp, name))
    sel = exp.selection
    if isinstance(sel, str | bytes):
        raise InvalidInputError("selection", sel, "12 values, each 0 or 1")
    sel = as_finite_vector("selection", sel, 12)
    if not np.all((sel == 0.0) | (sel == 1.0)):
        raise InvalidInputError("selection", exp.selection, "12 values, each 0 or 1")
    out["selection"] = tuple(float(x) for x in sel)
    if exp.posture_gain is not None and np.ndim(exp.posture_gain) == 0:
        out["posture_gain"] = check_positive("posture_gain", exp.posture_gain, allow_zero=True)
    direction = as_finite_vector("motion_direction", exp.motion_direction, 3)
    if not direction.any():
        raise InvalidInputError("motion_direction", exp.motion_direction, "a non-zero 3-vector")
    out["motion_direction"] = tuple(float(x) for x in direction)
    for name in (
        "gravity_compensation",
        "velocity_feedforward",
        "friction_feedforward",
        "inertia_feedforward",
        "rest_start",
    ):
        if not isinstance(getattr(exp, name), bool | np.bool_):
            raise InvalidInputError(name, getattr(exp, name), "True or False")
        out[name] = bool(getattr(exp, name))
    return out


def prefixed(exc: InvalidInputError, prefix: str) -> InvalidInputError:
    """``exc`` again with its field written ``prefix.field`` (``task.duration``)."""
    return type(exc)(f"{prefix}.{exc.field}", exc.value, exc.expected, exc.detail)
