"""A point payload the URDF leaves out (a tool, a sensor): in a URDF, or in a model's inertia.

A spec file may carry one ``[payload]`` table (what ``flexarm identify`` writes
for a calibrated arm)::

    [payload]
    frame = "hand"             # a rigid link of the URDF
    position = [0.05, 0, 0]    # in the link's frame [m]
    mass = 0.3                 # [kg]

:func:`add_payload` writes it into a URDF as a link on a fixed joint (Pinocchio
merges it into the body that carries ``frame``); :func:`payload_inertia` is the
same mass as a :class:`pinocchio.Inertia` in that body's joint frame, for code that
changes a model in place (a calibration weighing the payload).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from lxml import etree

from .exceptions import InvalidInputError, InvalidSpecError, URDFError

__all__ = [
    "PAYLOAD_LINK",
    "Payload",
    "add_payload",
    "load_payload",
    "parse_payload",
    "payload_inertia",
]

#: Name of the link :func:`add_payload` adds.
PAYLOAD_LINK = "flexarm_payload"
#: Rotational inertia written for the point mass [kg m^2] (some tools need one > 0).
_POINT_INERTIA = 1e-12
_KEYS = ("frame", "position", "mass")


@dataclass(frozen=True)
class Payload:
    """A point mass the URDF leaves out (a tool, a sensor), at a point of a frame.

    Attributes:
        frame: The frame (link or frame name of the arm's URDF).
        position: Its position in the frame's coordinates ``(3,)`` [m].
        mass: Its mass [kg], >= 0.
    """

    frame: str
    position: tuple[float, float, float]
    mass: float = 0.0

    def __post_init__(self):
        if not isinstance(self.frame, str) or not self.frame:
            raise InvalidInputError("payload.frame", self.frame, "a frame name")
        try:
            pos = tuple(float(x) for x in self.position)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError("payload.position", self.position, "three numbers [m]") from exc
        if len(pos) != 3 or not all(np.isfinite(pos)):
            raise InvalidInputError("payload.position", self.position, "three finite numbers [m]")
        object.__setattr__(self, "position", pos)
        m = self.mass
        if isinstance(m, bool) or not isinstance(m, int | float) or not np.isfinite(m) or m < 0:
            raise InvalidInputError("payload.mass", m, "a mass >= 0 [kg]")
        object.__setattr__(self, "mass", float(m))


def parse_payload(data, field: str = "payload") -> Payload:
    """A spec file's ``[payload]`` table as a :class:`Payload`.

    Raises:
        InvalidSpecError: not a table, an unknown or missing key, a bad value.
    """
    if not isinstance(data, Mapping):
        raise InvalidSpecError(field, data, "a [payload] table (frame, position, mass)")
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise InvalidSpecError(f"{field}.{unknown[0]}", data[unknown[0]], f"one of {_KEYS}")
    missing = [k for k in _KEYS if k not in data]
    if missing:
        raise InvalidSpecError(f"{field}.{missing[0]}", None, "a value (key missing)")
    try:
        return Payload(data["frame"], data["position"], data["mass"])
    except InvalidInputError as exc:  # the spec file's error class, the same field
        raise InvalidSpecError(exc.field, exc.value, exc.expected, exc.detail) from exc


def load_payload(path) -> Payload | None:
    """The ``[payload]`` table of spec file ``path``, or ``None`` if it has none.

    Raises:
        InvalidSpecError: an unreadable file, invalid TOML or a bad ``[payload]``.
    """
    from .spec_file import read_spec_file

    data = read_spec_file(path)
    return parse_payload(data["payload"]) if "payload" in data else None


def add_payload(urdf_text: str, payload: Payload) -> str:
    """The URDF with ``payload`` as a point-mass link fixed to its frame's link.

    Raises:
        URDFError: the frame is not a link of the URDF, or is an elastic link
            (its point would move with the deflection: put the payload on a rigid
            link, the hand or a flange), or the URDF already has a payload.
    """
    root = etree.fromstring(urdf_text.encode())
    links = {el.get("name") for el in root.findall("link")}
    if payload.frame not in links:
        raise URDFError(f"payload frame {payload.frame!r} is not a link of the URDF")
    if PAYLOAD_LINK in links:
        raise URDFError(f"the URDF already has a payload (link {PAYLOAD_LINK!r})")
    if f"{payload.frame}_tip" in links:
        raise URDFError(
            f"payload frame {payload.frame!r} is a flexible link: place the payload on a rigid "
            "link (the hand, a flange)"
        )
    if payload.mass == 0.0:
        return urdf_text
    x, y, z = (repr(float(v)) for v in payload.position)
    i = repr(_POINT_INERTIA)
    link = etree.SubElement(root, "link", name=PAYLOAD_LINK)
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    etree.SubElement(inertial, "mass", value=repr(payload.mass))
    etree.SubElement(inertial, "inertia", ixx=i, ixy="0", ixz="0", iyy=i, iyz="0", izz=i)
    joint = etree.SubElement(root, "joint", name=f"{PAYLOAD_LINK}_joint", type="fixed")
    etree.SubElement(joint, "parent", link=payload.frame)
    etree.SubElement(joint, "child", link=PAYLOAD_LINK)
    etree.SubElement(joint, "origin", xyz=f"{x} {y} {z}", rpy="0 0 0")
    etree.indent(root, space="  ")
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="utf-8").decode()


def payload_inertia(model: pin.Model, payload: Payload) -> tuple[int, pin.Inertia]:
    """``(joint id, inertia)``: the payload as a point mass in the frame's joint frame.

    Args:
        model: The arm's model (``payload.frame`` one of its frames).
        payload: The payload.
    """
    from .frames import frame_id

    frame = model.frames[frame_id(model, payload.frame, "payload.frame")]
    c = frame.placement.act(np.asarray(payload.position, dtype=float))
    inertia = np.eye(3) * (_POINT_INERTIA if payload.mass > 0 else 0.0)  # as add_payload writes
    return frame.parentJoint, pin.Inertia(payload.mass, c, inertia)
