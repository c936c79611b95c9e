"""Turn a rigid-arm URDF into a lumped-parameter flexible-arm URDF.

For every :class:`~flexarm.spec.FlexibleLinkSpec` the named link is split at the
tip of its elastic part. Two passive prismatic joints (along ``axes[0]`` then
``axes[1]`` of the link frame) are inserted there, the lumped mass is moved to a
new tip link, and the link's original child joint is re-attached to that tip
link so that, with zero deflection, every original frame keeps its pose.

The spring data (stiffness, damping, rest position and which joints are passive)
is written into the URDF inside a ``<flexarm>`` element, so the file alone
describes the flexible arm; :func:`flexarm.model.FlexibleModel.from_urdf` reads it
back. yourdfpy drops elements it does not know when it writes a file, so the
``<flexarm>`` element is added with lxml after yourdfpy has written the robot,
and what yourdfpy dropped from the input (``<transmission>``, ``<gazebo>``,
``<mimic>``, ...) is put back by :mod:`flexarm.urdf_passthrough`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yourdfpy
from lxml import etree

from .exceptions import InvalidSpecError, URDFError
from .links.bodies import Body
from .links.chains import build_chain, link_geometry
from .spec import LINK_MODELS, FlexibleLinkSpec
from .urdf_passthrough import carry_through

__all__ = [
    "FLEXARM_TAG",
    "CouplingRecord",
    "FlexarmElement",
    "SpringRecord",
    "load_rigid_urdf",
    "make_flexible",
    "read_flexarm_element",
]

FLEXARM_TAG = "flexarm"
_AXIS_VECTORS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
#: Smallest accepted angle between a deflection axis and the link direction [deg].
MIN_AXIS_ANGLE_DEG = 10.0


def spring_joint_name(link: str, axis: str) -> str:
    """Name of the passive prismatic joint of ``link`` along ``axis``."""
    return f"{link}_flex_{axis}"


def tip_link_name(link: str) -> str:
    """Name of the link that carries the lumped mass of ``link``."""
    return f"{link}_tip"


def load_rigid_urdf(urdf: str | Path) -> yourdfpy.URDF:
    """Read a URDF (path or XML text) with yourdfpy, without meshes.

    Raises:
        URDFError: the file does not exist or is not a well-formed URDF.
    """
    text = _read_text(urdf)
    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"{_label(urdf)} is not well-formed XML: {exc}") from exc
    _check_structure(root, _label(urdf))
    try:
        import io

        robot = yourdfpy.URDF.load(
            io.BytesIO(text.encode()),
            build_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            # Mesh paths are copied as written; nothing is resolved or loaded here.
            filename_handler=yourdfpy.filename_handler_null,
        )
    except Exception as exc:  # yourdfpy raises assorted errors on bad files
        raise URDFError(f"{_label(urdf)} is not a valid URDF: {exc}") from exc
    if robot.robot is None or not robot.robot.links:
        raise URDFError(f"{_label(urdf)} is not a valid URDF: it has no links")
    names = [j.name for j in robot.robot.joints]
    for joint in robot.robot.joints:
        if joint.parent is None or joint.child is None:
            raise URDFError(f"{_label(urdf)}: joint {joint.name!r} lacks a parent or child link")
    if len(set(names)) != len(names):
        raise URDFError(f"{_label(urdf)}: duplicate joint names")
    return robot


@dataclass(frozen=True)
class SpringRecord:
    """One spring as written in the ``<flexarm>`` element.

    Attributes:
        joint: Name of the passive joint (prismatic, or revolute in the finer
            link models).
        link: Name of the flexible link it belongs to.
        axis: What the spring measures: the local deflection axis (``"x"``,
            ``"y"`` or ``"z"``; ``paper`` and ``beam``), ``"slope_<axis>"``
            (``beam2``), ``"bend_<axis>"`` or ``"twist"`` (``precise``).
        stiffness: Spring stiffness [N/m] or [N m/rad].
        damping: Structural damping coefficient [N s/m] or [N m s/rad].
        rest: Rest position [m] or [rad].
    """

    joint: str
    link: str
    axis: str
    stiffness: float
    damping: float
    rest: float


@dataclass(frozen=True)
class CouplingRecord:
    """An off-diagonal entry of the stiffness and damping matrices (symmetric).

    Attributes:
        joints: The two spring joints it couples.
        stiffness: :math:`K_{ab} = K_{ba}` [N/rad or N m/m, mixed units].
        damping: :math:`C_{ab} = C_{ba}`.
    """

    joints: tuple[str, str]
    stiffness: float
    damping: float


def _resolve_axes(spec: FlexibleLinkSpec, tip: np.ndarray) -> tuple[str, str]:
    """The spec's deflection axes, defaulted and checked against the link direction."""
    dist = float(np.linalg.norm(tip))
    if spec.axes is None:
        if dist < 1e-12:
            return ("y", "z")
        along = int(np.argmax(np.abs(tip)))
        return tuple(a for i, a in enumerate(("x", "y", "z")) if i != along)
    if dist >= 1e-12:
        d = tip / dist
        for a in spec.axes:
            angle = math.degrees(math.acos(min(1.0, abs(float(np.dot(_AXIS_VECTORS[a], d))))))
            if angle < MIN_AXIS_ANGLE_DEG:
                raise InvalidSpecError(
                    "axes",
                    spec.axes,
                    f"deflection axes at least {MIN_AXIS_ANGLE_DEG:g} deg from the direction "
                    f"of link {spec.link!r}",
                    f"axis {a!r} is {angle:.1f} deg from it, an axial spring; the default "
                    "takes the two axes perpendicular to the link",
                )
    return spec.axes


def make_flexible(
    urdf: str | Path,
    specs: Sequence[FlexibleLinkSpec],
    output: str | Path | None = None,
    model: str | None = None,
    segments: int | None = None,
) -> str:
    """Write the flexible version of a rigid-arm URDF.

    Args:
        urdf: Path of the rigid URDF, or its XML text.
        specs: One specification per flexible link.
        output: If given, the flexible URDF is written there (only after every
            check has passed: on error nothing is written).
        model: If given, the link model of every link (one of
            :data:`~flexarm.spec.LINK_MODELS`), overriding the specs' own.
        segments: If given, the ``precise`` model's segment count for every link.

    Returns:
        The flexible URDF as XML text.

    Raises:
        URDFError: the input is not a valid URDF.
        InvalidSpecError: a specification names an unknown link, a link with no
            (or several) child joints, or asks for more mass than the link has.
    """
    specs = list(specs)
    for i, s in enumerate(specs):
        if not isinstance(s, FlexibleLinkSpec):
            raise InvalidSpecError(f"specs[{i}]", s, "a FlexibleLinkSpec")
    if model is not None and model not in LINK_MODELS:
        raise InvalidSpecError("model", model, f"one of {', '.join(LINK_MODELS)}")
    overrides = {k: v for k, v in (("model", model), ("segments", segments)) if v is not None}
    if overrides:
        specs = [dataclasses.replace(s, **overrides) for s in specs]
    if not specs:
        raise InvalidSpecError("specs", specs, "at least one flexible link")
    names = [s.link for s in specs]
    if len(set(names)) != len(names):
        raise InvalidSpecError("link", names, "each link named once")

    src = load_rigid_urdf(urdf)
    robot = copy.deepcopy(src.robot)
    links = {link.name: link for link in robot.links}
    existing = set(links) | {j.name for j in robot.joints}
    records: list[SpringRecord] = []
    couplings: list[CouplingRecord] = []
    link_rows = []

    for spec in specs:
        if spec.link not in links:
            raise InvalidSpecError(
                "link", spec.link, f"a link of {robot.name!r} (one of {', '.join(sorted(links))})"
            )
        children = [j for j in robot.joints if j.parent == spec.link]
        if len(children) != 1:
            raise InvalidSpecError(
                "link",
                spec.link,
                "a link with exactly one child joint to split at",
                f"it has {len(children)} child joints",
            )
        child = children[0]
        link = links[spec.link]
        link_mass = float(link.inertial.mass) if link.inertial is not None else 0.0
        tip_mass = link_mass if spec.mass is None else spec.mass
        if tip_mass <= 0.0:
            raise InvalidSpecError(
                "mass", spec.mass, f"a lumped mass > 0 [kg] (link {spec.link!r} has no URDF mass)"
            )
        if tip_mass > link_mass * (1.0 + 1e-12) + 1e-15:
            raise InvalidSpecError(
                "mass", tip_mass, f"at most the URDF mass of {spec.link!r}, {link_mass} kg"
            )
        child_origin = np.eye(4) if child.origin is None else np.asarray(child.origin, float)
        tip = np.asarray(spec.tip if spec.tip is not None else child_origin[:3, 3], float)
        T_tip = np.eye(4)
        T_tip[:3, 3] = tip
        axes = _resolve_axes(spec, tip)
        if axes != spec.axes:
            spec = dataclasses.replace(spec, axes=axes)
        if spec.model != "paper":
            _check_rod_mass(spec, tip_mass)
            geom = link_geometry(spec, tip, axes, _AXIS_VECTORS)
            chain = build_chain(spec, geom, tip_mass)
            new_names = [ld.name for ld in chain.links] + [jd.name for jd in chain.joints]
            _check_clash(spec, new_names, existing)
            existing |= set(new_names)
            _keep_rest_on_root(link, link_mass, tip_mass, chain.root_body)
            robot.links += [_urdf_link(ld) for ld in chain.links]
            robot.joints += [_urdf_joint(jd, spec.length) for jd in chain.joints]
            child.parent = chain.tip_link
            child.origin = np.linalg.solve(T_tip, child_origin)
            for sd in chain.springs:
                records.append(
                    SpringRecord(sd.joint, spec.link, sd.axis, sd.stiffness, sd.damping, 0.0)
                )
            couplings += [
                CouplingRecord((c.joint_a, c.joint_b), c.stiffness, c.damping)
                for c in chain.couplings
            ]
            link_rows.append((spec, tip_mass))
            continue

        new_names = [spring_joint_name(spec.link, a) for a in spec.axes]
        new_names += [f"{n}_link" for n in new_names[:1]] + [tip_link_name(spec.link)]
        _check_clash(spec, new_names, existing)
        existing |= set(new_names)

        # Redistribute the mass: the rigid root keeps what is not lumped.
        rest_mass = link_mass - tip_mass
        if rest_mass <= 1e-12 * max(link_mass, 1.0):
            link.inertial = None
        else:
            scale = rest_mass / link_mass
            link.inertial = yourdfpy.Inertial(
                origin=link.inertial.origin,
                mass=rest_mass,
                inertia=np.asarray(link.inertial.inertia, float) * scale,
            )

        mid_link = yourdfpy.Link(name=new_names[2])
        tip_link = yourdfpy.Link(
            name=new_names[3],
            inertial=yourdfpy.Inertial(origin=np.eye(4), mass=tip_mass, inertia=np.zeros((3, 3))),
        )
        limit = yourdfpy.Limit(effort=1e6, velocity=1e3, lower=-spec.length, upper=spec.length)
        j0 = yourdfpy.Joint(
            name=new_names[0],
            type="prismatic",
            parent=spec.link,
            child=mid_link.name,
            origin=T_tip,
            axis=np.array(_AXIS_VECTORS[spec.axes[0]]),
            limit=copy.deepcopy(limit),
        )
        j1 = yourdfpy.Joint(
            name=new_names[1],
            type="prismatic",
            parent=mid_link.name,
            child=tip_link.name,
            origin=np.eye(4),
            axis=np.array(_AXIS_VECTORS[spec.axes[1]]),
            limit=copy.deepcopy(limit),
        )
        child.parent = tip_link.name
        child.origin = np.linalg.solve(T_tip, child_origin)
        robot.links += [mid_link, tip_link]
        robot.joints += [j0, j1]
        for axis, k in zip(spec.axes, spec.stiffness, strict=True):
            damping = 2.0 * spec.damping_ratio * math.sqrt(k * tip_mass)
            records.append(
                SpringRecord(spring_joint_name(spec.link, axis), spec.link, axis, k, damping, 0.0)
            )
        link_rows.append((spec, tip_mass))

    text = yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    xml = text.write_xml_string()
    root = etree.fromstring(xml.encode() if isinstance(xml, str) else xml)
    # What yourdfpy dropped (transmissions, gazebo, mimic, ...) goes back in (the split renames
    # nothing, see urdf_passthrough); an input's own <flexarm> springs join the new element.
    source = etree.fromstring(_read_text(urdf).encode())
    carry_through(source, root)
    element = _flexarm_element(link_rows, records, couplings)
    for old in source.findall(FLEXARM_TAG):
        element.extend(copy.deepcopy(c) for c in old if isinstance(c.tag, str))
    root.append(element)
    etree.indent(root, space="  ")
    out = etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="utf-8").decode()
    if output is not None:
        Path(output).write_text(out)
    return out


def _check_clash(spec, new_names, existing) -> None:
    clash = sorted(set(new_names) & existing)
    if clash:
        raise InvalidSpecError("link", spec.link, "no name clash", f"{clash[0]} exists")


def _check_rod_mass(spec: FlexibleLinkSpec, elastic_mass: float) -> None:
    if spec.rod_mass > elastic_mass * (1.0 + 1e-12):
        raise InvalidSpecError(
            "mass",
            elastic_mass,
            f"at least the rod's own mass {spec.rod_mass:.6g} kg [kg]",
            f"link {spec.link!r}: the rod is heavier than the link",
        )


def _keep_rest_on_root(link, link_mass: float, elastic_mass: float, rod_share: Body | None):
    """The root keeps what is not elastic (scaled as in the paper model) plus the rod share."""
    rest = None
    rest_mass = link_mass - elastic_mass
    if rest_mass > 1e-12 * max(link_mass, 1.0):
        T = (
            np.asarray(link.inertial.origin, float)
            if link.inertial.origin is not None
            else np.eye(4)
        )
        inertia = np.asarray(link.inertial.inertia, float) * (rest_mass / link_mass)
        rest = Body(rest_mass, T[:3, 3].copy(), T[:3, :3] @ inertia @ T[:3, :3].T)
    body = rest
    if rod_share is not None and rod_share.mass > 0.0:
        body = rod_share if body is None else body + rod_share
    link.inertial = None if body is None else _urdf_inertial(body)


def _urdf_inertial(body: Body):
    T = np.eye(4)
    T[:3, 3] = body.com
    return yourdfpy.Inertial(
        origin=T, mass=body.mass, inertia=0.5 * (body.inertia + body.inertia.T)
    )


def _urdf_link(ld):
    if ld.body is None or ld.body.mass <= 0.0:
        return yourdfpy.Link(name=ld.name)
    return yourdfpy.Link(name=ld.name, inertial=_urdf_inertial(ld.body))


def _urdf_joint(jd, length: float):
    if jd.type == "fixed":
        return yourdfpy.Joint(
            name=jd.name, type="fixed", parent=jd.parent, child=jd.child, origin=jd.origin
        )
    bound = length if jd.type == "prismatic" else 0.5 * math.pi
    return yourdfpy.Joint(
        name=jd.name,
        type=jd.type,
        parent=jd.parent,
        child=jd.child,
        origin=jd.origin,
        axis=np.asarray(jd.axis, float),
        limit=yourdfpy.Limit(effort=1e6, velocity=1e3, lower=-bound, upper=bound),
    )


def _flexarm_element(link_rows, records, couplings=()) -> etree._Element:
    el = etree.Element(FLEXARM_TAG, version="1")
    el.append(etree.Comment(" Lumped-parameter springs written by flexarm; SI units. "))
    for spec, tip_mass in link_rows:
        attrs = {
            "link": spec.link,
            "length": repr(spec.length),
            "EI_y": repr(spec.EI_y),
            "EI_z": repr(spec.EI_z),
            "mass": repr(tip_mass),
            "axes": " ".join(spec.axes),
            "damping_ratio": repr(spec.damping_ratio),
        }
        if spec.GJ is not None:
            attrs["GJ"] = repr(spec.GJ)
        if spec.tip is not None:
            attrs["tip"] = " ".join(repr(t) for t in spec.tip)
        if spec.model != "paper":  # the paper model's element stays as it always was
            attrs["model"] = spec.model
            if spec.model == "precise":
                attrs["segments"] = str(spec.segments)
            for key in ("diameter", "density", "mass_per_length"):
                if getattr(spec, key) is not None:
                    attrs[key] = repr(getattr(spec, key))
        etree.SubElement(el, "flexible_link", attrs)
    for r in records:
        etree.SubElement(
            el,
            "spring",
            joint=r.joint,
            link=r.link,
            axis=r.axis,
            stiffness=repr(r.stiffness),
            damping=repr(r.damping),
            rest=repr(r.rest),
        )
    for c in couplings:
        etree.SubElement(
            el,
            "coupling",
            joints=" ".join(c.joints),
            stiffness=repr(c.stiffness),
            damping=repr(c.damping),
        )
    return el


class FlexarmElement(NamedTuple):
    """The contents of a ``<flexarm>`` element.

    Attributes:
        links: The flexible-link specifications.
        springs: The spring records.
        couplings: The off-diagonal stiffness entries.
    """

    links: list
    springs: list
    couplings: list


def read_flexarm_element(xml: str) -> FlexarmElement:
    """Read the ``<flexarm>`` element of a flexible URDF.

    Returns:
        The flexible-link specifications, the spring records and the stiffness
        couplings. All are empty for a URDF without a ``<flexarm>`` element (a
        rigid arm).

    Raises:
        URDFError: malformed XML or a malformed ``<flexarm>`` element.
    """
    try:
        root = etree.fromstring(xml.encode() if isinstance(xml, str) else xml)
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"not well-formed XML: {exc}") from exc
    specs, records, couplings = [], [], []
    for el in root.findall(FLEXARM_TAG):
        try:
            for fl in el.findall("flexible_link"):
                a = dict(fl.attrib)
                kwargs = {
                    "link": a["link"],
                    "length": float(a["length"]),
                    "EI_y": float(a["EI_y"]),
                    "EI_z": float(a["EI_z"]),
                    "mass": float(a["mass"]),
                    "axes": tuple(a.get("axes", "y z").split()),
                    "damping_ratio": float(a.get("damping_ratio", 0.0)),
                }
                if "GJ" in a:
                    kwargs["GJ"] = float(a["GJ"])
                if "tip" in a:
                    kwargs["tip"] = tuple(float(t) for t in a["tip"].split())
                if "model" in a:
                    kwargs["model"] = a["model"]
                if "segments" in a:
                    kwargs["segments"] = int(a["segments"])
                for key in ("diameter", "density", "mass_per_length"):
                    if key in a:
                        kwargs[key] = float(a[key])
                specs.append(FlexibleLinkSpec(**kwargs))
            for sp in el.findall("spring"):
                a = sp.attrib
                records.append(
                    SpringRecord(
                        a["joint"],
                        a.get("link", ""),
                        a.get("axis", ""),
                        float(a["stiffness"]),
                        float(a.get("damping", 0.0)),
                        float(a.get("rest", 0.0)),
                    )
                )
            for cp in el.findall("coupling"):
                joints = tuple(cp.attrib["joints"].split())
                if len(joints) != 2:
                    raise ValueError(f"coupling needs two joints, has {joints}")
                couplings.append(
                    CouplingRecord(
                        joints, float(cp.attrib["stiffness"]), float(cp.attrib.get("damping", 0.0))
                    )
                )
        except (KeyError, ValueError) as exc:
            raise URDFError(f"malformed <{FLEXARM_TAG}> element: {exc!r}") from exc
    return FlexarmElement(specs, records, couplings)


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


def _read_text(urdf: str | Path) -> str:
    if isinstance(urdf, Path) or (isinstance(urdf, str) and not urdf.lstrip().startswith("<")):
        path = Path(urdf)
        try:
            return path.read_text()
        except OSError as exc:
            raise URDFError(f"cannot read URDF {str(path)!r}: {exc}") from exc
    if isinstance(urdf, str):
        return urdf
    raise URDFError(f"expected a URDF path or XML text, got {type(urdf).__name__}")


def _label(urdf) -> str:
    if isinstance(urdf, Path) or (isinstance(urdf, str) and not urdf.lstrip().startswith("<")):
        return f"URDF {str(urdf)!r}"
    return "URDF text"
