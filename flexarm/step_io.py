"""The physics step's inputs and a period's result: their checks, :class:`StepPeriod`,
the error text of a failed step.

:func:`check_step_inputs` is what :meth:`flexarm.integrator.SemiImplicitEuler.step`
and :meth:`~flexarm.integrator.SemiImplicitEuler.advance` run on their inputs
(once a period for ``advance``): plain float vectors of the right size pass on a
sum of squares, anything else goes through :func:`~flexarm.input_checks.as_finite_vector`
and its error.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .exceptions import InvalidInputError
from .input_checks import as_finite_vector
from .input_numbers import MAX_MAGNITUDE
from .state import SystemState

__all__ = ["StepPeriod", "check_step_count", "check_step_inputs", "step_drivers"]

#: :data:`~flexarm.input_numbers.MAX_MAGNITUDE` squared, for :func:`_plain`.
_MAX_SQUARED = MAX_MAGNITUDE**2
_F64 = np.dtype(np.float64)


class StepPeriod(NamedTuple):
    """What :meth:`SemiImplicitEuler.advance` returns for ``n`` steps.

    Attributes:
        f_r: Internal force :math:`\\mu/\\Delta t` of the last step, ``(6,)`` [N, N m].
        impulse: Its impulse :math:`\\mu` (constrained rows) [N s, N m s].
        closure_max: Largest closure error :math:`\\max|c(q)|` after each step (all six
            directions) [m or rad].
    """

    f_r: np.ndarray
    impulse: np.ndarray
    closure_max: float


def check_step_inputs(system, state, tau, servo_gain, velocity_command):
    """``(tau, servo_gain, velocity_command)`` checked for one step of ``system``.

    Args:
        system: The integrator's :class:`~flexarm.cooperative.CooperativeSystem`.
        state: Must be a :class:`~flexarm.state.SystemState` of ``system``.
        tau: Joint torques ``(n_theta,)`` [N m] or ``None``.
        servo_gain: Servo gains ``(n_theta,)`` >= 0 [N m s/rad] or ``None``.
        velocity_command: Commanded joint rates ``(n_theta,)`` [rad/s] or ``None``
            (needs a gain).

    Raises:
        InvalidInputError: ``state`` of another system, a vector of the wrong
            shape or with NaN/inf, a negative servo gain, or a command without a gain.
    """
    if not isinstance(state, SystemState) or state.system is not system:
        raise InvalidInputError("state", type(state).__name__, "a SystemState of this system")
    n = system.fmodel.n_theta
    if _plain(tau, n) and _plain(servo_gain, n) and _plain(velocity_command, n):
        if servo_gain is None:
            if velocity_command is None:
                return tau, servo_gain, velocity_command
        elif min(servo_gain.tolist()) >= 0.0:
            return tau, servo_gain, velocity_command
    if tau is not None:
        tau = as_finite_vector("tau", tau, n)
    if servo_gain is not None:
        servo_gain = as_finite_vector("servo_gain", servo_gain, n)
        if np.any(servo_gain < 0.0):
            raise InvalidInputError("servo_gain", servo_gain, "gains >= 0 [N m s/rad]")
    if velocity_command is not None:
        if servo_gain is None:
            raise InvalidInputError(
                "velocity_command", velocity_command, "a servo_gain to act through"
            )
        velocity_command = as_finite_vector("velocity_command", velocity_command, n)
    return tau, servo_gain, velocity_command


def check_step_count(n) -> None:
    """``n`` steps of a period: a whole number >= 0.

    Raises:
        InvalidInputError: Anything else (a bool, a float, a negative number).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise InvalidInputError("n", n, "a whole number of steps >= 0")


def _plain(x, n: int) -> bool:
    """``x`` is ``None`` or a float vector ``(n,)`` that :func:`as_finite_vector` accepts as it is.

    Its sum of squares bounds every entry (NaN and inf fail it); anything else
    goes through the full check and its error.
    """
    return x is None or (
        type(x) is np.ndarray and x.dtype is _F64 and x.shape == (n,) and x.dot(x) <= _MAX_SQUARED
    )


def step_drivers(state, tau, servo_gain, velocity_command) -> str:
    """Which inputs drove a failed step, by size (for the solver's error message)."""
    parts = [f"|q| = {np.max(np.abs(state.q)):.3g}", f"|v| = {np.max(np.abs(state.v)):.3g}"]
    for name, x in (
        ("tau", tau),
        ("servo_gain", servo_gain),
        ("velocity_command", velocity_command),
    ):
        if x is not None:
            parts.append(f"|{name}| = {np.max(np.abs(x), initial=0.0):.3g}")
    return "(step inputs: largest " + ", ".join(parts) + ")"
