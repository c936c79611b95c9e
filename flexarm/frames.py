"""Frame lookup by name that never leaks a Pinocchio error.

URDF links and joints live in separate namespaces, so a URDF may name a link
and a joint alike (``hand`` the link, ``hand`` the joint that carries it).
Pinocchio then holds a ``BODY`` and a ``JOINT`` frame of that name, and
``Model.getFrameId(name)`` raises a bare ``ValueError`` ("Several frames match
the filter"). :func:`frame_id` resolves such a name the way a user means it
when asking for a *frame* (a hand, a tool): the body frame of the link, or an
operational frame, in that order of preference. A name that stays ambiguous
raises :class:`~flexarm.exceptions.InvalidInputError` listing the candidates.
"""

from __future__ import annotations

import pinocchio as pin

from .exceptions import InvalidInputError

__all__ = ["FRAME_PREFERENCE", "frame_candidates", "frame_id"]

#: Frame types tried in order when several frames share a name.
FRAME_PREFERENCE = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)


def frame_candidates(model: pin.Model, name: str) -> list[tuple[int, pin.FrameType]]:
    """All frames called ``name``: ``[(frame id, frame type), ...]`` in model order."""
    return [(i, f.type) for i, f in enumerate(model.frames) if f.name == name]


def frame_id(model: pin.Model, name: str, field: str = "frame") -> int:
    """Index of the frame called ``name`` in ``model``.

    A unique name returns its frame. A name shared by several frames (a link
    and a joint of the same name) returns the single ``BODY`` frame, else the
    single ``OP_FRAME`` frame, of that name.

    Args:
        model: The Pinocchio model.
        name: The frame name.
        field: Name of the argument, for the error message.

    Raises:
        InvalidInputError: no frame of that name, or several and none of them
            a unique body or operational frame (the message lists them).
    """
    if not isinstance(name, str):
        raise InvalidInputError(field, name, "a frame name (str)")
    found = frame_candidates(model, name)
    if len(found) == 1:
        return found[0][0]
    if not found:
        close = sorted({f.name for f in model.frames if name.lower() in f.name.lower()})
        hint = f"frames with a similar name: {close[:8]}" if close else ""
        raise InvalidInputError(field, name, "a frame name of the model", hint)
    for kind in FRAME_PREFERENCE:
        of_kind = [i for i, t in found if t == kind]
        if len(of_kind) == 1:
            return of_kind[0]
    listed = ", ".join(f"{i} ({t.name})" for i, t in found)
    raise InvalidInputError(
        field, name, "a frame name that identifies one body or operational frame", listed
    )
