"""Reading a URDF: its text from a path or a string, checked before a parser sees it.

:func:`read_urdf_text` (a path or the XML itself, as UTF-8 text),
:func:`load_rigid_urdf` (yourdfpy's model, without meshes, after flexarm's own
checks of the element structure and of the tree, :mod:`flexarm.urdf_check`) and
:func:`urdf_label`, the name a message gives a URDF.
"""

from __future__ import annotations

import io
from pathlib import Path

import yourdfpy
from lxml import etree

from .exceptions import URDFError
from .urdf_check import check_urdf_tree

__all__ = ["load_rigid_urdf", "read_urdf_text", "urdf_label"]


def load_rigid_urdf(urdf: str | Path) -> yourdfpy.URDF:
    """Read a URDF (path or XML text) with yourdfpy, without meshes.

    Raises:
        URDFError: the file does not exist or is not a well-formed URDF.
    """
    text = read_urdf_text(urdf)
    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"{urdf_label(urdf)} is not well-formed XML: {exc}") from exc
    _check_structure(root, urdf_label(urdf))
    check_urdf_tree(root, urdf_label(urdf))
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(text.encode()),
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
        path = Path(urdf)
        if path.is_dir():
            raise URDFError(f"URDF {str(path)!r} is a folder, not a URDF file")
        if not path.exists():
            raise URDFError(f"URDF {str(path)!r} not found")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise URDFError(f"cannot read URDF {str(path)!r}: {exc.strerror or exc}") from exc
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise URDFError(
                f"URDF {str(path)!r} is not UTF-8 text (undecodable byte at offset {exc.start})"
            ) from exc
    if isinstance(urdf, str):
        return urdf
    raise URDFError(f"expected a URDF path or XML text, got {type(urdf).__name__}")


def urdf_label(urdf) -> str:
    """How messages name a URDF: ``URDF 'path'`` or ``URDF text``."""
    if isinstance(urdf, Path) or (isinstance(urdf, str) and not urdf.lstrip().startswith("<")):
        return f"URDF {str(urdf)!r}"
    return "URDF text"
