"""The ``<flexarm>`` element of a flexible URDF: what Pinocchio does not model.

Pinocchio knows nothing of joint stiffness, so :func:`flexarm.make_flexible`
writes the springs into the URDF itself, in one ``<flexarm>`` element (added
with lxml after yourdfpy has written the robot, since yourdfpy drops unknown
elements)::

    <flexarm version="1">
      <flexible_link link="link3" length="0.359" EI_y="288.1" ... />
      <spring joint="link3_flex_y" link="link3" axis="y" stiffness="18680.2" damping="4.57" rest="0.0"/>
      <coupling joints="link3_flex_y link3_slope_y" stiffness="-..." damping="-..."/>
    </flexarm>

SI units throughout. :func:`read_flexarm_element` reads it back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from lxml import etree

from .exceptions import InvalidSpecError, URDFError
from .input_checks import MAX_MAGNITUDE
from .spec import FlexibleLinkSpec

__all__ = [
    "FLEXARM_TAG",
    "CouplingRecord",
    "FlexarmElement",
    "SpringRecord",
    "flexarm_element",
    "read_flexarm_element",
]

FLEXARM_TAG = "flexarm"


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


def flexarm_element(link_rows, records, couplings=()) -> etree._Element:
    """The ``<flexarm>`` element: flexible links, springs and couplings.

    Args:
        link_rows: ``(spec, elastic mass [kg])`` per flexible link.
        records: The :class:`SpringRecord` of every spring.
        couplings: The :class:`CouplingRecord` of every off-diagonal entry.
    """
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
            if spec.torsion:
                attrs["torsion"] = "true"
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


def _attr(a, key: str, where: str, default, low: float | None = None) -> float:
    """Attribute ``key`` of ``a`` as a finite float (>= ``low``), else ``ValueError``."""
    if key not in a and default is not None:
        return float(default)
    text = a[key]
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"{where} {key}={text!r} is not a number") from None
    if not math.isfinite(x) or abs(x) > MAX_MAGNITUDE:
        raise ValueError(f"{where} {key}={text!r}, expected a finite number <= {MAX_MAGNITUDE:g}")
    if low is not None and x < low:
        raise ValueError(f"{where} {key}={text!r}, expected >= {low:g}")
    return x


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
            specs += [_link_spec(dict(fl.attrib)) for fl in el.findall("flexible_link")]
            records += [_spring_record(sp.attrib) for sp in el.findall("spring")]
            couplings += [_coupling_record(cp.attrib) for cp in el.findall("coupling")]
        except (KeyError, ValueError, InvalidSpecError) as exc:
            raise URDFError(f"malformed <{FLEXARM_TAG}> element: {exc}") from exc
    return FlexarmElement(specs, records, couplings)


def _link_spec(a: dict) -> FlexibleLinkSpec:
    """A ``<flexible_link>`` element's attributes as its spec (raises ``KeyError``/``ValueError``)."""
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
    if "torsion" in a:
        if a["torsion"] not in ("true", "false"):
            raise ValueError(f"torsion must be 'true' or 'false', is {a['torsion']!r}")
        kwargs["torsion"] = a["torsion"] == "true"
    for key in ("diameter", "density", "mass_per_length"):
        if key in a:
            kwargs[key] = float(a[key])
    return FlexibleLinkSpec(**kwargs)


def _spring_record(a) -> SpringRecord:
    """A ``<spring>`` element's attributes as its record."""
    where = f"<spring joint={a.get('joint')!r}>"
    return SpringRecord(
        a["joint"],
        a.get("link", ""),
        a.get("axis", ""),
        _attr(a, "stiffness", where, None, low=0.0),
        _attr(a, "damping", where, 0.0, low=0.0),
        _attr(a, "rest", where, 0.0),
    )


def _coupling_record(a) -> CouplingRecord:
    """A ``<coupling>`` element's attributes as its record."""
    joints = tuple(a["joints"].split())
    if len(joints) != 2:
        raise ValueError(f"coupling needs two joints, has {joints}")
    where = f"<coupling joints={a['joints']!r}>"
    return CouplingRecord(
        joints, _attr(a, "stiffness", where, None), _attr(a, "damping", where, 0.0)
    )
