"""Turn a rigid-arm URDF into a lumped-parameter flexible-arm URDF.

For every :class:`~flexarm.spec.FlexibleLinkSpec` the named link is split at the
tip of its elastic part. In the paper's model (Fig. 5) two passive prismatic
joints (along ``axes[0]`` then ``axes[1]`` of the link frame) are inserted
there and the lumped mass is moved to a new tip link; the finer link models
insert the chain of :mod:`flexarm.links.chains` instead. The link's original
child joint is re-attached to the tip link so that, with zero deflection, every
original frame keeps its pose.

Flexible joints (:class:`~flexarm.joint_spec.FlexibleJointSpec`, ``joints=``) are
written after the links by :mod:`flexarm.flexible_joints`: the actuated joint
becomes the motor side, a rotor body and a passive spring joint of the same axis
carry the link.

The spring data (stiffness, damping, rest position and which joints are passive)
is written into the URDF inside a ``<flexarm>`` element
(:mod:`flexarm.flexarm_element`), so the file alone describes the flexible arm; :func:`flexarm.model.FlexibleModel.from_urdf` reads it
back. yourdfpy drops elements it does not know when it writes a file, so the
``<flexarm>`` element is added with lxml after yourdfpy has written the robot,
and what yourdfpy dropped from the input (``<transmission>``, ``<gazebo>``,
``<mimic>``, ...) is put back by :mod:`flexarm.urdf_passthrough`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yourdfpy
from lxml import etree

from .exceptions import InvalidSpecError
from .flexarm_element import (
    FLEXARM_TAG,
    CouplingRecord,
    FlexarmElement,
    SpringRecord,
    flexarm_element,
    read_flexarm_element,
)
from .flexible_joints import insert_flexible_joint
from .input_checks import check_output_file
from .input_files import check_not_an_input
from .joint_spec import FlexibleJointSpec
from .links.chains import build_chain, link_geometry
from .links.urdf import keep_rest_on_root, urdf_joint, urdf_link
from .spec import LINK_MODELS, FlexibleLinkSpec
from .urdf_passthrough import carry_through
from .urdf_read import load_rigid_urdf, parse_urdf_xml, read_urdf_text

__all__ = [
    "FLEXARM_TAG",
    "CouplingRecord",
    "FlexarmElement",
    "SpringRecord",
    "load_rigid_urdf",
    "make_flexible",
    "read_flexarm_element",
]

_AXIS_VECTORS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
#: Smallest accepted angle between a deflection axis and the link direction [deg].
MIN_AXIS_ANGLE_DEG = 10.0


def spring_joint_name(link: str, axis: str) -> str:
    """Name of the passive prismatic joint of ``link`` along ``axis``."""
    return f"{link}_flex_{axis}"


def tip_link_name(link: str) -> str:
    """Name of the link that carries the lumped mass of ``link``."""
    return f"{link}_tip"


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


@dataclasses.dataclass
class _Build:
    """The robot being split and what the splits have recorded so far."""

    robot: object
    links: dict
    existing: set
    records: list = dataclasses.field(default_factory=list)
    couplings: list = dataclasses.field(default_factory=list)
    link_rows: list = dataclasses.field(default_factory=list)
    joint_rows: list = dataclasses.field(default_factory=list)


class _Split(NamedTuple):
    """Where one link is split: its child joint, masses [kg] and tip transform."""

    spec: FlexibleLinkSpec
    link: object
    child: object
    link_mass: float
    tip_mass: float
    child_origin: np.ndarray
    T_tip: np.ndarray


def make_flexible(
    urdf: str | Path,
    specs: Sequence[FlexibleLinkSpec],
    output: str | Path | None = None,
    model: str | None = None,
    segments: int | None = None,
    torsion: bool | None = None,
    joints: Sequence[FlexibleJointSpec] = (),
) -> str:
    """Write the flexible version of a rigid-arm URDF.

    Args:
        urdf: Path of the rigid URDF, or its XML text.
        specs: One specification per flexible link (may be empty with ``joints``).
        output: If given, the flexible URDF is written there (only after every
            check has passed: on error nothing is written).
        model: If given, the link model of every link (one of
            :data:`~flexarm.spec.LINK_MODELS`), overriding the specs' own.
        segments: If given, the ``precise`` model's segment count for every link.
        torsion: If given, every link's ``torsion`` (a twist coordinate for the
            ``beam``, ``beam2`` and ``beam2c`` models, see :class:`~flexarm.spec.FlexibleLinkSpec`).
        joints: One specification per flexible joint
            (:class:`~flexarm.joint_spec.FlexibleJointSpec`, :mod:`flexarm.flexible_joints`).

    Returns:
        The flexible URDF as XML text.

    Raises:
        URDFError: the input is not a valid URDF.
        InvalidSpecError: a specification names an unknown link, a link with no
            (or several) child joints, or asks for more mass than the link has; a
            joint specification names an unknown joint, one that is not actuated
            or a continuous one (field ``joint[i].joint``).
    """
    target = None if output is None else check_output_file("output", output)
    if isinstance(urdf, str | Path) and not str(urdf).lstrip().startswith("<"):
        check_not_an_input("output", output, (urdf,))  # never overwrite the input URDF
    joints = _checked_joints(joints)
    specs = _checked_specs(specs, model, segments, torsion, allow_none=bool(joints))
    robot = copy.deepcopy(load_rigid_urdf(urdf).robot)
    links = {link.name: link for link in robot.links}
    build = _Build(robot, links, set(links) | {j.name for j in robot.joints})
    for spec in specs:
        split = _split_point(build, spec)
        if split.spec.model == "paper":
            _insert_springs(build, split)
        else:
            _insert_chain(build, split)
        build.link_rows.append((split.spec, split.tip_mass))
    for i, spec in enumerate(joints):
        record, row = insert_flexible_joint(build.robot, spec, build.existing, f"joint[{i}]")
        build.records.append(record)
        build.joint_rows.append(row)
    out = _write_xml(build, urdf)
    if output is not None:
        target.write_text(out, encoding="utf-8")
    return out


def _listed(items, kind: type, field: str, item_field: str) -> list:
    """``items`` (one ``kind`` or an iterable of them) as a list, each checked.

    Raises:
        InvalidSpecError: not an iterable (field ``field``), or an element that is no
            ``kind`` (field ``<item_field>[i]``).
    """
    if isinstance(items, kind):
        return [items]
    if isinstance(items, str | bytes) or not isinstance(items, Iterable):
        raise InvalidSpecError(field, items, f"a list of {kind.__name__}")
    items = list(items)
    for i, s in enumerate(items):
        if not isinstance(s, kind):
            raise InvalidSpecError(f"{item_field}[{i}]", s, f"a {kind.__name__}")
    return items


def _checked_joints(joints) -> list[FlexibleJointSpec]:
    """The flexible-joint specs as a list (each a :class:`FlexibleJointSpec`, each joint once)."""
    joints = _listed(joints, FlexibleJointSpec, "joints", "joint")
    names = [s.joint for s in joints]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise InvalidSpecError(f"joint[{i}].joint", name, "each joint named once")
    return joints


def _checked_specs(
    specs, model, segments, torsion=None, allow_none: bool = False
) -> list[FlexibleLinkSpec]:
    """The specs with ``model``/``segments``/``torsion`` applied; distinct links, at least one.

    ``allow_none``: no link is fine (the arm has flexible joints).
    """
    specs = _listed(specs, FlexibleLinkSpec, "specs", "specs")
    if model is not None and model not in LINK_MODELS:
        raise InvalidSpecError("model", model, f"one of {', '.join(LINK_MODELS)}")
    given = (("model", model), ("segments", segments), ("torsion", torsion))
    overrides = {k: v for k, v in given if v is not None}
    if overrides:
        specs = [dataclasses.replace(s, **overrides) for s in specs]
    if not specs and not allow_none:
        raise InvalidSpecError("specs", specs, "at least one flexible link (or joint)")
    names = [s.link for s in specs]
    if len(set(names)) != len(names):
        raise InvalidSpecError("link", names, "each link named once")
    return specs


def _split_point(build: _Build, spec: FlexibleLinkSpec) -> _Split:
    """Check the link of ``spec`` and find its split: child joint, masses, tip, axes."""
    robot, links = build.robot, build.links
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
    return _Split(spec, link, child, link_mass, tip_mass, child_origin, T_tip)


def _insert_chain(build: _Build, split: _Split) -> None:
    """The finer link models: the chain of :mod:`flexarm.links.chains` at the split."""
    spec, tip = split.spec, split.T_tip[:3, 3]
    geom = link_geometry(spec, tip, spec.axes, _AXIS_VECTORS)
    chain = build_chain(spec, geom, split.tip_mass)
    new_names = [ld.name for ld in chain.links] + [jd.name for jd in chain.joints]
    _check_clash(spec, new_names, build.existing)
    build.existing |= set(new_names)
    keep_rest_on_root(split.link, split.link_mass, split.tip_mass, chain.root_body)
    build.robot.links += [urdf_link(ld) for ld in chain.links]
    build.robot.joints += [urdf_joint(jd, spec.length) for jd in chain.joints]
    split.child.parent = chain.tip_link
    split.child.origin = np.linalg.solve(split.T_tip, split.child_origin)
    for sd in chain.springs:
        build.records.append(
            SpringRecord(sd.joint, spec.link, sd.axis, sd.stiffness, sd.damping, 0.0)
        )
    build.couplings += [
        CouplingRecord((c.joint_a, c.joint_b), c.stiffness, c.damping) for c in chain.couplings
    ]


def _insert_springs(build: _Build, split: _Split) -> None:
    """The paper's model (Fig. 5): two prismatic springs and the lumped tip mass."""
    spec, link, link_mass, tip_mass = split.spec, split.link, split.link_mass, split.tip_mass
    new_names = [spring_joint_name(spec.link, a) for a in spec.axes]
    new_names += [f"{n}_link" for n in new_names[:1]] + [tip_link_name(spec.link)]
    _check_clash(spec, new_names, build.existing)
    build.existing |= set(new_names)
    # Redistribute the mass: the rigid root keeps what is not lumped.
    rest_mass = link_mass - tip_mass
    if rest_mass <= 1e-12 * max(link_mass, 1.0):
        link.inertial = None
    else:
        link.inertial = yourdfpy.Inertial(
            origin=link.inertial.origin,
            mass=rest_mass,
            inertia=np.asarray(link.inertial.inertia, float) * (rest_mass / link_mass),
        )
    mid_link = yourdfpy.Link(name=new_names[2])
    tip_link = yourdfpy.Link(
        name=new_names[3],
        inertial=yourdfpy.Inertial(origin=np.eye(4), mass=tip_mass, inertia=np.zeros((3, 3))),
    )
    limit = yourdfpy.Limit(effort=1e6, velocity=1e3, lower=-spec.length, upper=spec.length)
    joints = [
        yourdfpy.Joint(
            name=new_names[k],
            type="prismatic",
            parent=parent,
            child=child,
            origin=origin,
            axis=np.array(_AXIS_VECTORS[spec.axes[k]]),
            limit=copy.deepcopy(limit),
        )
        for k, parent, child, origin in (
            (0, spec.link, mid_link.name, split.T_tip),
            (1, mid_link.name, tip_link.name, np.eye(4)),
        )
    ]
    split.child.parent = tip_link.name
    split.child.origin = np.linalg.solve(split.T_tip, split.child_origin)
    build.robot.links += [mid_link, tip_link]
    build.robot.joints += joints
    for axis, k in zip(spec.axes, spec.stiffness, strict=True):
        damping = 2.0 * spec.damping_ratio * math.sqrt(k * tip_mass)
        build.records.append(
            SpringRecord(spring_joint_name(spec.link, axis), spec.link, axis, k, damping, 0.0)
        )


def _write_xml(build: _Build, urdf) -> str:
    """The split robot as URDF text, with what yourdfpy dropped and the ``<flexarm>`` element."""
    text = yourdfpy.URDF(
        robot=build.robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    xml = text.write_xml_string()
    root = etree.fromstring(xml.encode() if isinstance(xml, str) else xml)
    # What yourdfpy dropped (transmissions, gazebo, mimic, ...) goes back in (the split renames
    # nothing, see urdf_passthrough); an input's own <flexarm> springs join the new element.
    source = parse_urdf_xml(read_urdf_text(urdf))
    carry_through(source, root)
    element = flexarm_element(build.link_rows, build.records, build.couplings, build.joint_rows)
    for old in source.findall(FLEXARM_TAG):
        element.extend(copy.deepcopy(c) for c in old if isinstance(c.tag, str))
    root.append(element)
    etree.indent(root, space="  ")
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="utf-8").decode()


def _check_clash(spec, new_names, existing) -> None:
    clash = sorted(set(new_names) & existing)
    if clash:
        raise InvalidSpecError("link", spec.link, "no name clash", f"{clash[0]} exists")
