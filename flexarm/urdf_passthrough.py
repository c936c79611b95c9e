"""Carry what flexarm does not model through a URDF rewrite.

:func:`flexarm.make_flexible` edits the robot with yourdfpy, which writes back
only links, joints and materials, and drops on the way every element it does
not know: top-level ``<transmission>``, ``<gazebo>`` and vendor elements, and
inside joints ``<mimic>``, ``<safety_controller>`` and the extra attributes of
``<dynamics>`` (Gazebo's ``K``, ``D``, ...). :func:`carry_through` puts them
back with lxml after yourdfpy has written the file (as the ``<flexarm>``
element is added), so the flexible URDF still works in the user's other tools.

*What the split renames.* Nothing: it adds ``<link>_flex_<axis>`` joints and
``<link>_tip`` links and re-parents the flexible link's child joint onto
``<link>_tip``, but every original link and joint keeps its name, so
references to them (a transmission's ``<joint name>``, a ``<gazebo
reference>``) stay valid; references to the flexible link itself name its
rigid root, which keeps the link's visuals and frame. The ``renames`` map is
still applied to everything carried, for rewrites that do rename:
:func:`flexarm.cooperative.combine_urdfs` prefixes every name of each arm and
carries the arms' transmissions and Gazebo elements with their references
prefixed.

Not restored on purpose: the parts the split rewrites (``<inertial>`` of a
flexible link, ``<origin>``/``<parent>`` of its child joint) and what yourdfpy
writes itself.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

from lxml import etree

__all__ = [
    "MODELLED_CHILDREN",
    "MODELLED_ELEMENTS",
    "carry_through",
    "rename_references",
    "unmodelled_elements",
]

#: Top-level elements that yourdfpy writes back itself (plus flexarm's own).
MODELLED_ELEMENTS = frozenset({"link", "joint", "material", "flexarm"})
#: Children of links and joints that the split rewrites or yourdfpy writes: never restored.
MODELLED_CHILDREN = frozenset({"inertial", "origin", "parent", "child", "axis", "limit"})


def rename_references(element: etree._Element, renames: Mapping[str, str]) -> etree._Element:
    """A deep copy of ``element`` with every reference to a renamed link or joint updated.

    A reference is any attribute value or element text equal to a key of
    ``renames`` (``<joint name="j">`` of a transmission, ``<gazebo
    reference="l">``, a plugin's ``<jointName>j</jointName>``).
    """
    out = copy.deepcopy(element)
    if not renames:
        return out
    for el in out.iter():
        if not isinstance(el.tag, str):
            continue
        for key, value in el.attrib.items():
            if value in renames:
                el.set(key, renames[value])
        if el.text is not None and el.text.strip() in renames:
            el.text = el.text.replace(el.text.strip(), renames[el.text.strip()])
    return out


def unmodelled_elements(root: etree._Element) -> list[etree._Element]:
    """Top-level elements of a ``<robot>`` that yourdfpy does not write back."""
    return [el for el in root if isinstance(el.tag, str) and el.tag not in MODELLED_ELEMENTS]


def carry_through(
    source: etree._Element,
    output: etree._Element,
    renames: Mapping[str, str] | None = None,
) -> list[etree._Element]:
    """Put back into ``output`` what yourdfpy dropped from ``source`` (in place).

    * every top-level element yourdfpy does not model (:func:`unmodelled_elements`),
      appended in source order;
    * inside each link and joint present in both: child elements whose tag is
      missing from the output element, and missing attributes of children that
      occur once in both (``<dynamics K D mu_coulomb ...>``), except the
      :data:`MODELLED_CHILDREN`.

    Args:
        source: The input ``<robot>`` element.
        output: The rewritten ``<robot>`` element.
        renames: Old name → new name of links and joints (applied to what is
            carried).

    Returns:
        The top-level elements appended.
    """
    renames = dict(renames or {})
    for tag in ("link", "joint"):
        targets = {el.get("name"): el for el in output.findall(tag)}
        for src in source.findall(tag):
            dst = targets.get(renames.get(src.get("name"), src.get("name")))
            if dst is None:
                continue
            for child in src:
                if not isinstance(child.tag, str) or child.tag in MODELLED_CHILDREN:
                    continue
                present = dst.findall(child.tag)
                if not present:
                    dst.append(rename_references(child, renames))
                elif len(present) == 1 and len(src.findall(child.tag)) == 1:
                    for key, value in child.attrib.items():
                        if key not in present[0].attrib:
                            present[0].set(key, renames.get(value, value))
    added = []
    for el in unmodelled_elements(source):
        new = rename_references(el, renames)
        new.tail = None
        output.append(new)
        added.append(new)
    return added
