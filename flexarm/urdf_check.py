"""Checks of a URDF's physical data before Pinocchio or yourdfpy read it.

urdfdom (inside ``pin.buildModelFromXML``) prints its own message for a
``<mass value="abc">`` and loads the link massless; yourdfpy writes a joint
whose child link does not exist without complaint. :func:`check_urdf_tree`
refuses such files with a :class:`~flexarm.exceptions.URDFError` naming the
link or joint and the attribute:

* every ``<mass value>`` a finite number >= 0 [kg], every ``<inertia>``
  entry finite, the inertia matrix positive semi-definite to a relative
  1e-9 of its trace (rounding of the written decimals). The triangle
  inequality of a rigid body's moments is not required: flexarm's own link
  models write axial-only inertias (a rod's twist share, ``(0, 0, I)``);
* every ``<origin xyz rpy>`` finite, and every other numeric attribute
  (``<limit>``, ``<dynamics>``, ``<axis>`` (not zero), geometry sizes, mesh
  scales) a finite number, so that urdfdom never prints its own error;
* every joint's parent and child a ``<link>`` of the file, link and joint
  names unique.
"""

from __future__ import annotations

import math

import numpy as np

from .exceptions import URDFError

__all__ = ["check_urdf_tree"]

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Relative tolerance of the inertia checks (decimals written to a file).
_INERTIA_TOL = 1e-9


def _numbers(text: str | None, count: int, where: str, label: str) -> list[float]:
    if count == 1 and text is not None and text != text.strip():
        raise URDFError(f"{label}: {where} = {text!r} has spaces around the number")
    try:
        values = [float(x) for x in (text or "").split()]
    except ValueError:
        raise URDFError(f"{label}: {where} = {text!r} is not {count} numbers") from None
    if len(values) != count or not all(math.isfinite(x) for x in values):
        raise URDFError(f"{label}: {where} = {text!r}, expected {count} finite numbers")
    return values


def _check_inertial(link, label: str) -> None:
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    if mass is not None:
        (m,) = _numbers(mass.get("value"), 1, f"link {name!r} <mass value>", label)
        if m < 0.0:
            raise URDFError(f"{label}: link {name!r} <mass value> = {m!r}, expected >= 0 [kg]")
    origin = inertial.find("origin")
    if origin is not None:
        for key in ("xyz", "rpy"):
            if origin.get(key) is not None:
                _numbers(origin.get(key), 3, f"link {name!r} inertial <origin {key}>", label)
    inertia = inertial.find("inertia")
    if inertia is None:
        return
    vals = {}
    for key in _INERTIA_KEYS:
        where = f"link {name!r} <inertia {key}>"
        (vals[key],) = _numbers(inertia.get(key, "0"), 1, where, label)
    matrix = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(matrix)
    tol = _INERTIA_TOL * max(float(np.sum(np.abs(moments))), 1e-300)
    if moments[0] < -tol:
        raise URDFError(
            f"{label}: link {name!r} <inertia> is not positive semi-definite "
            f"(principal moments {moments.tolist()} kg m^2)"
        )


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

#: Numeric attributes of URDF elements: (element tag, attribute) -> count of numbers.
_NUMERIC = {
    ("origin", "xyz"): 3,
    ("origin", "rpy"): 3,
    ("limit", "lower"): 1,
    ("limit", "upper"): 1,
    ("limit", "effort"): 1,
    ("limit", "velocity"): 1,
    ("dynamics", "damping"): 1,
    ("dynamics", "friction"): 1,
    ("axis", "xyz"): 3,
    ("box", "size"): 3,
    ("cylinder", "radius"): 1,
    ("cylinder", "length"): 1,
    ("sphere", "radius"): 1,
    ("mesh", "scale"): 3,
}


def _check_numeric_attributes(root, label: str) -> None:
    """Every numeric attribute of the robot a finite number (or 3), named by its element."""
    for el in root.iter():
        if not isinstance(el.tag, str) or (
            el.getparent() is not None and el.getparent().tag == "flexarm"
        ):
            continue
        for key, text in el.attrib.items():
            count = _NUMERIC.get((el.tag, key))
            if count is None:
                continue
            owner = next((a for a in el.iterancestors() if a.tag in ("link", "joint")), None)
            where = f"<{el.tag} {key}>"
            if owner is not None:
                where = f"{owner.tag} {owner.get('name')!r} {where}"
            _numbers(text, count, where, label)
    for axis in root.iter("axis"):
        if axis.get("xyz") is not None and not any(
            _numbers(axis.get("xyz"), 3, "<axis xyz>", label)
        ):
            joint = axis.getparent()
            raise URDFError(f"{label}: joint {joint.get('name')!r} <axis xyz> is zero")


def check_urdf_tree(root, label: str) -> None:
    """Raise :class:`URDFError` for bad masses, inertias, origins or joint references.

    Args:
        root: The ``<robot>`` element (lxml).
        label: How to name the file in the message (``URDF 'arm.urdf'``).
    """
    links = [el.get("name") for el in root.findall("link")]
    joints = [el.get("name") for el in root.findall("joint")]
    for kind, names in (("link", links), ("joint", joints)):
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise URDFError(f"{label}: {kind} name {dup[0]!r} used more than once")
    known = set(links)
    _check_numeric_attributes(root, label)
    for el in root.findall("link"):
        _check_inertial(el, label)
    for el in root.findall("joint"):
        if el.get("type") not in _JOINT_TYPES:
            raise URDFError(
                f"{label}: joint {el.get('name')!r} type={el.get('type')!r}, expected one of "
                f"{', '.join(_JOINT_TYPES)}"
            )
        for end in ("parent", "child"):
            ref = el.find(end)
            target = None if ref is None else ref.get("link")
            if target is not None and target not in known:
                raise URDFError(
                    f"{label}: joint {el.get('name')!r} <{end} link={target!r}> names no "
                    "link of the file"
                )
        origin = el.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                if origin.get(key) is not None:
                    where = f"joint {el.get('name')!r} <origin {key}>"
                    _numbers(origin.get(key), 3, where, label)
