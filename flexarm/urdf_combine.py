"""Two arm URDFs joined into one (the tree of a cooperative pair).

:func:`combine_urdfs` prefixes every name of each arm (``arm1_``, ``arm2_``,
references renamed with them, :mod:`flexarm.urdf_passthrough`), fixes each
arm's root link to a common ``world`` at its base placement and merges the
arms' ``<flexarm>`` elements.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pinocchio as pin
from lxml import etree

from .exceptions import URDFError
from .urdf_passthrough import MODELLED_ELEMENTS, rename_references
from .urdf_read import read_urdf_text
from .urdf_swap import FLEXARM_TAG

__all__ = ["combine_urdfs"]


def _prefix_urdf(root: etree._Element, prefix: str) -> list[etree._Element]:
    """Prefix every link, joint, material and flexarm name of a robot element.

    Other top-level elements (``<transmission>``, ``<gazebo>``, ...) are kept
    with their references to the arm's links and joints prefixed
    (:func:`flexarm.urdf_passthrough.rename_references`).
    """
    out = []
    renames = {
        el.get("name"): prefix + el.get("name")
        for el in root
        if el.tag in ("link", "joint") and el.get("name")
    }
    for el in root:
        if not isinstance(el.tag, str):
            continue
        if el.tag not in MODELLED_ELEMENTS:
            out.append(rename_references(el, renames))
            continue
        el = etree.fromstring(etree.tostring(el))
        if el.tag in ("link", "joint", "material"):
            el.set("name", prefix + el.get("name"))
        for sub in el.iter():
            if not isinstance(sub.tag, str):
                continue
            if sub.tag in ("parent", "child") and sub.get("link"):
                sub.set("link", prefix + sub.get("link"))
            if sub.tag == "mimic" and sub.get("joint"):
                sub.set("joint", prefix + sub.get("joint"))
            if sub.tag == "material" and sub is not el and sub.get("name"):
                sub.set("name", prefix + sub.get("name"))
            if sub.tag in ("spring", "flexible_link"):
                for key in ("joint", "link"):
                    if sub.get(key):
                        sub.set(key, prefix + sub.get(key))
            if sub.tag == "coupling" and sub.get("joints"):
                sub.set("joints", " ".join(prefix + j for j in sub.get("joints").split()))
        if el.tag in ("link", "joint", "material", FLEXARM_TAG):
            out.append(el)
    return out


def combine_urdfs(
    urdfs: Sequence[str | Path],
    base_placements: Sequence[pin.SE3],
    prefixes: Sequence[str] = ("arm1_", "arm2_"),
) -> str:
    """One URDF holding several arms under a common ``world`` link.

    Each arm's names get its prefix; arm *i*'s root link is fixed to ``world``
    at ``base_placements[i]`` (``transform_base_to_world``).
    """
    robot = etree.Element("robot", name="cooperative")
    etree.SubElement(robot, "link", name="world")
    for urdf, base, prefix in zip(urdfs, base_placements, prefixes, strict=True):
        text = read_urdf_text(urdf)
        try:
            root = etree.fromstring(text.encode())
        except etree.XMLSyntaxError as exc:
            raise URDFError(f"arm URDF is not well-formed XML: {exc}") from exc
        links = [el.get("name") for el in root.findall("link")]
        children = {j.find("child").get("link") for j in root.findall("joint")}
        roots = [n for n in links if n not in children]
        if len(roots) != 1:
            raise URDFError(f"arm URDF must have exactly one root link, has {roots}")
        robot.extend(_prefix_urdf(root, prefix))
        joint = etree.SubElement(robot, "joint", name=f"{prefix}base_joint", type="fixed")
        etree.SubElement(joint, "parent", link="world")
        etree.SubElement(joint, "child", link=prefix + roots[0])
        xyz = " ".join(repr(float(x)) for x in base.translation)
        rpy = " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(base.rotation))
        etree.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    # Merge the per-arm <flexarm> elements into one.
    blocks = robot.findall(FLEXARM_TAG)
    if blocks:
        merged = etree.SubElement(robot, FLEXARM_TAG, version="1")
        for b in blocks:
            merged.extend(list(b))
            robot.remove(b)
    return etree.tostring(robot, pretty_print=True).decode()
