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
  names unique; the joints a tree: no joint whose parent is its child, no
  link that is the child of two joints, exactly one root link and every link
  reached from it (a kinematic loop otherwise; urdfdom printed "Two root links
  found" or "No root link found" of its own, and a loop reached Pinocchio as
  "Model does not have any body named ...");
* **plausibility**, each bound with its reason in the message: a link at most
  :data:`MAX_LINK_MASS` (100 t; the heaviest industrial arms weigh about 5 t
  in all, and 1e30 kg is a unit slip), a principal moment of inertia at most
  :data:`MAX_LINK_INERTIA` (1e6 kg m^2: 100 t at 3 m), a joint's position
  limits ordered (``lower <= upper``), its velocity and effort limits not
  negative (the URDF specification's absolute values; a negative one reached
  the QP law as an empty box), its Coulomb friction at most its effort limit
  (none of the 810 joints of example-robot-data with both exceeds it).
"""

from __future__ import annotations

import math

import numpy as np

from .exceptions import URDFError

__all__ = ["check_urdf_tree"]

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Heaviest link accepted [kg] (module docstring).
MAX_LINK_MASS = 1e5
#: Largest principal moment of inertia of a link accepted [kg m^2] (module docstring).
MAX_LINK_INERTIA = 1e6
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
        if m > MAX_LINK_MASS:
            raise URDFError(
                f"{label}: link {name!r} <mass value> = {m!r} kg, expected at most "
                f"{MAX_LINK_MASS:g} kg (100 t: no arm has a link that heavy; the heaviest "
                "industrial arms weigh about 5 t in all; check the unit)"
            )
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
    if moments[-1] > MAX_LINK_INERTIA:
        raise URDFError(
            f"{label}: link {name!r} <inertia> has a principal moment {moments[-1]:.4g} kg m^2, "
            f"expected at most {MAX_LINK_INERTIA:g} kg m^2 (a 100 t body at 3 m; check the unit)"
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
    ("color", "rgba"): 4,
    ("mimic", "multiplier"): 1,
    ("mimic", "offset"): 1,
    ("safety_controller", "soft_lower_limit"): 1,
    ("safety_controller", "soft_upper_limit"): 1,
    ("safety_controller", "k_position"): 1,
    ("safety_controller", "k_velocity"): 1,
    ("calibration", "rising"): 1,
    ("calibration", "falling"): 1,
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
        _check_limits(el, label)
    _check_tree_shape(root, links, label)


def _check_limits(joint, label: str) -> None:
    """A joint's ``<limit>``: ``lower <= upper``, ``velocity`` and ``effort`` not negative."""
    limit = joint.find("limit")
    if limit is None:
        return
    name = joint.get("name")
    value = {
        k: float(limit.get(k)) for k in ("lower", "upper", "velocity", "effort") if limit.get(k)
    }
    if joint.get("type") in ("revolute", "prismatic") and value.get("lower", 0.0) > value.get(
        "upper", 0.0
    ):
        raise URDFError(
            f"{label}: joint {name!r} <limit lower={limit.get('lower')!r} "
            f"upper={limit.get('upper')!r}>, expected lower <= upper (the limits swapped?)"
        )
    for key, unit in (("velocity", "rad/s or m/s"), ("effort", "N m or N")):
        if value.get(key, 0.0) < 0.0:
            raise URDFError(
                f"{label}: joint {name!r} <limit {key}={limit.get(key)!r}>, expected >= 0 "
                f"[{unit}] (a limit is a magnitude; the URDF specification's absolute value)"
            )
    dynamics = joint.find("dynamics")
    friction = None if dynamics is None else dynamics.get("friction")
    effort = value.get("effort", 0.0)
    if friction and effort > 0.0 and float(friction) > effort:
        raise URDFError(
            f"{label}: joint {name!r} <dynamics friction={friction!r}> above its <limit "
            f"effort={limit.get('effort')!r}>, expected at most the effort limit [N m or N] "
            "(the motor could never move the joint)"
        )


def _check_tree_shape(root, links: list, label: str) -> None:
    """The joints form one tree over the links (module docstring)."""
    parent_of, children = {}, {}
    for el in root.findall("joint"):
        name = el.get("name")
        parent = el.find("parent").get("link") if el.find("parent") is not None else None
        child = el.find("child").get("link") if el.find("child") is not None else None
        if parent is None or child is None:
            continue  # named by the structure check of flexarm.urdf_read
        if parent == child:
            raise URDFError(f"{label}: joint {name!r} has link {child!r} as its parent and child")
        if child in parent_of:
            raise URDFError(
                f"{label}: link {child!r} is the child of joints {parent_of[child][0]!r} and "
                f"{name!r} (a kinematic loop: a URDF is a tree, each link one parent joint)"
            )
        parent_of[child] = (name, parent)
        children.setdefault(parent, []).append(child)
    roots = [n for n in links if n not in parent_of]
    if not links:
        raise URDFError(f"{label} is not a valid URDF: it has no links")
    if len(roots) != 1:
        what = (
            "no root link (the joints close a loop)"
            if not roots
            else (
                f"{len(roots)} root links ({', '.join(repr(r) for r in roots[:5])}): every link but "
                "one must be the child of a joint"
            )
        )
        raise URDFError(f"{label}: {what}")
    reached, todo = {roots[0]}, [roots[0]]
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    lost = [n for n in links if n not in reached]
    if lost:
        raise URDFError(
            f"{label}: link {lost[0]!r} is not reached from the root link {roots[0]!r} "
            "(its joints close a kinematic loop)"
        )
