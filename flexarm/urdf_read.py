"""Reading a URDF: its text from a path or a string, checked before a parser sees it.

:func:`read_urdf_text` (a path or the XML itself, as UTF-8 text; a path is
opened by :mod:`flexarm.input_files`: a regular file of at most 256 MiB, never
a FIFO or a device), :func:`parse_urdf_xml` (lxml with no limit on the size of
one text node: libxml2's default refuses a comment above 10 MB, "Comment too
big found", in a valid 60 MB URDF; entities are never expanded),
:func:`load_rigid_urdf` (yourdfpy's model, without meshes, after flexarm's own
checks of the element structure and of the tree, :mod:`flexarm.urdf_check`;
yourdfpy gets the text without comments, so that its own parser never logs
an error of its own) and :func:`urdf_label`, the name a message gives a URDF.
"""

from __future__ import annotations

import io
from pathlib import Path

import yourdfpy
from lxml import etree

from .exceptions import URDFError
from .input_files import FILE_LIMITS, read_text
from .urdf_check import check_urdf_tree

__all__ = ["load_rigid_urdf", "parse_urdf_xml", "read_urdf_text", "urdf_label"]

#: lxml's parser of URDF text: no size limit on a text node (huge_tree), no entity
#: expansion (a URDF needs none, and unlimited expansion is the "billion laughs").
_PARSER = etree.XMLParser(huge_tree=True, resolve_entities=False, no_network=True)


def parse_urdf_xml(xml: str | bytes, label: str = "URDF text"):
    """The root element of URDF text (:data:`_PARSER`).

    Raises:
        URDFError: text that is not well-formed XML, naming ``label``.
    """
    data = xml.encode() if isinstance(xml, str) else xml
    try:
        return etree.fromstring(data, _PARSER)
    except (etree.XMLSyntaxError, ValueError) as exc:
        raise URDFError(f"{label} is not well-formed XML: {exc}") from exc


def load_rigid_urdf(urdf: str | Path) -> yourdfpy.URDF:
    """Read a URDF (path or XML text) with yourdfpy, without meshes.

    Raises:
        URDFError: the file does not exist or is not a well-formed URDF.
    """
    root = parse_urdf_xml(read_urdf_text(urdf), urdf_label(urdf))
    _check_structure(root, urdf_label(urdf))
    check_urdf_tree(root, urdf_label(urdf))
    etree.strip_tags(root, etree.Comment)  # yourdfpy's parser refuses comments above 10 MB
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(etree.tostring(root)),
            build_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            # Mesh paths are copied as written; nothing is resolved or loaded here.
            filename_handler=yourdfpy.filename_handler_null,
        )
    except Exception as exc:  # yourdfpy raises assorted errors on bad files
        raise URDFError(f"{urdf_label(urdf)} is not a valid URDF: {exc}") from exc
    if robot.robot is None or not robot.robot.links:
        raise URDFError(f"{urdf_label(urdf)} is not a valid URDF: it has no links")
    names = [j.name for j in robot.robot.joints]
    for joint in robot.robot.joints:
        if joint.parent is None or joint.child is None:
            raise URDFError(
                f"{urdf_label(urdf)}: joint {joint.name!r} lacks a parent or child link"
            )
    if len(set(names)) != len(names):
        raise URDFError(f"{urdf_label(urdf)}: duplicate joint names")
    return robot


def _check_structure(root, label: str) -> None:
    """Name the offending element before yourdfpy fails with an opaque error."""
    if root.tag != "robot":
        raise URDFError(f"{label} is not a URDF: root element is <{root.tag}>, expected <robot>")
    for tag in ("link", "joint"):
        for el in root.findall(tag):
            if not el.get("name"):
                raise URDFError(f"{label}: a <{tag}> element has no name attribute")
    for joint in root.findall("joint"):
        for end in ("parent", "child"):
            el = joint.find(end)
            if el is None or not el.get("link"):
                raise URDFError(
                    f"{label}: joint {joint.get('name')!r} lacks a <{end} link=...> element"
                )


def read_urdf_text(urdf: str | Path) -> str:
    """The XML text of a URDF given as a path or as the text itself.

    Raises:
        URDFError: a folder, a missing or unreadable file, text that is not UTF-8,
            or neither a path nor a string.
    """
    if isinstance(urdf, Path) or (isinstance(urdf, str) and not urdf.lstrip().startswith("<")):

        def fail(problem: str, expected: str) -> URDFError:
            if expected == "UTF-8 text":
                return URDFError(f"URDF {str(urdf)!r} is not UTF-8 text ({problem})")
            if problem in ("not found", "is a folder"):
                tail = ", not a URDF file" if problem == "is a folder" else ""
                return URDFError(f"URDF {str(urdf)!r} {problem}{tail}")
            return URDFError(f"URDF {str(urdf)!r}: {problem}; expected {expected}")

        return read_text(urdf, fail, FILE_LIMITS["urdf"])
    if isinstance(urdf, str):
        return urdf
    raise URDFError(f"expected a URDF path or XML text, got {type(urdf).__name__}")


def urdf_label(urdf) -> str:
    """How messages name a URDF: ``URDF 'path'`` or ``URDF text``."""
    if isinstance(urdf, Path) or (isinstance(urdf, str) and not urdf.lstrip().startswith("<")):
        return f"URDF {str(urdf)!r}"
    return "URDF text"
