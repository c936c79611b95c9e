"""A user's own law at the boundary: its exceptions named, one line, the traceback kept.

flexarm's own laws are trusted (:func:`~flexarm.control.laws.interface.trusted_output`);
a law of the user's (``controller=`` an object, a factory or
``"package.module:factory"``) is called through :func:`call_user_law`, which
turns an exception of the law's own (a ``ZeroDivisionError`` in its
``command``) into a :class:`~flexarm.exceptions.ControllerError` naming the
law, the exception and when it happened; the original stays its
``__cause__``, which ``flexarm ... --debug`` prints as a traceback. A
:class:`~flexarm.exceptions.FlexarmError` the law raises passes unchanged.
"""

from __future__ import annotations

from flexarm.exceptions import ControllerError, FlexarmError

__all__ = ["call_user_law", "law_name"]


def law_name(law) -> str:
    """How a message names a law: its class as ``package.module.Class``."""
    cls = type(law)
    return f"{cls.__module__}.{cls.__qualname__}"


def call_user_law(law, method, *args, where: str = ""):
    """``method(*args)`` of the user's ``law``; its own exception as a :class:`ControllerError`.

    Args:
        law: The law (named in the message).
        method: The bound method to call (``law.command``, ``law.reset``, ...).
        *args: Its arguments.
        where: When, for the message (``"at t = 0.015 s"``).
    """
    try:
        return method(*args)
    except FlexarmError:
        raise
    except Exception as exc:
        raise ControllerError(law_name(law), exc, where) from exc
