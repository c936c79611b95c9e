"""Exceptions raised by flexarm.

Every error the library raises on purpose derives from :class:`FlexarmError`,
so ``except FlexarmError`` catches all of them. Errors about one bad input
derive from :class:`InvalidInputError`, which carries the field name, the
value received and what was expected.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ControllerError",
    "ConvergenceError",
    "FlexarmError",
    "FlexarmWarning",
    "GraspError",
    "InvalidInputError",
    "InvalidSpecError",
    "SingularityError",
    "SolverError",
    "URDFError",
]


class FlexarmError(Exception):
    """Root of every exception raised by flexarm."""


class FlexarmWarning(UserWarning):
    """A suspicious but usable input (for example a diameter that does not match EI)."""


class InvalidInputError(FlexarmError, ValueError):
    """An input has the wrong shape, type or value.

    Attributes:
        field: Name of the offending argument or field.
        value: The value received (possibly abbreviated).
        expected: Human-readable description of what was expected.
        detail: Further explanation (may be empty).
    """

    def __init__(self, field: str, value: Any, expected: str, detail: str = ""):
        self.field = field
        self.value = value
        self.expected = expected
        self.detail = detail
        shown = _abbreviate(value)
        message = f"{field}: got {shown}, expected {expected}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class InvalidSpecError(InvalidInputError):
    """A flexible-link specification (Python object or spec file) is invalid."""


class URDFError(FlexarmError):
    """A URDF cannot be read, is malformed, or lacks something flexarm needs."""


class GraspError(FlexarmError):
    """The hands are not at the object's grasp points (the loop does not close).

    Attributes:
        position_error: Largest distance between a hand and its grasp point [m].
        rotation_error: Largest angle between a hand and its grasp frame [rad].
    """

    def __init__(self, message: str, position_error: float, rotation_error: float):
        self.position_error = position_error
        self.rotation_error = rotation_error
        super().__init__(message)


class SingularityError(FlexarmError):
    """A Jacobian needed by the computation is singular (or too ill-conditioned)."""


class SolverError(FlexarmError):
    """The ProxSuite solve of a KKT system did not converge."""


class ConvergenceError(FlexarmError):
    """An iterative computation (statics, projection) did not converge."""


class ControllerError(FlexarmError):
    """A user's own control law raised an exception of its own (kept as ``__cause__``).

    Attributes:
        law: How the law is named (its class, ``package.module.Class``).
        error: The exception the law raised.
    """

    def __init__(self, law: str, error: BaseException, where: str = ""):
        self.law = law
        self.error = error
        at = f" {where}" if where else ""
        super().__init__(
            f"controller {law} raised {type(error).__name__}: {error}{at} (your law's own "
            "error; --debug shows its traceback)"
        )


def _abbreviate(value: Any) -> str:
    try:
        import numpy as np

        if isinstance(value, np.ndarray):
            if value.size <= 8:
                return f"array{np.array2string(value, precision=6)} (shape {value.shape})"
            return f"array of shape {value.shape}"
    except ImportError:  # pragma: no cover
        pass
    if isinstance(value, int) and value.bit_length() > 660:  # 200 digits: never printed whole
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except Exception:  # a user's object whose repr fails
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 200 else text[:197] + "..."
