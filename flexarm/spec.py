"""Specification of one flexible link (the paper's Fig. 5 lumped model).

A flexible link is modelled as in Konno & Uchiyama (1996) and section 5.2 of the
reference paper: its elastic part of length :math:`l` is a massless spring, the
lumped mass sits at the tip of the elastic part, and each bending direction is a
passive prismatic joint with the cantilever stiffness

.. math::

    k = \\frac{3\\,EI}{l^3} \\quad [\\mathrm{N/m}].

Torsion (``GJ``) is recorded for reference models but is not a degree of freedom
of the lumped model: the paper's ``e`` vector holds only the two bending
deflections of each link.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .exceptions import InvalidSpecError
from .validation import check_positive

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = ["FlexibleLinkSpec", "load_specs", "specs_from_dicts"]

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class FlexibleLinkSpec:
    """One flexible link of a rigid-arm URDF.

    Attributes:
        link: Name of the URDF link to make flexible. It must have exactly one
            child joint; the link is split at the tip of its elastic part.
        length: Length :math:`l` of the elastic part [m].
        EI_y: Bending stiffness for deflection along the first axis (``axes[0]``,
            the link's local y by default) [N m^2].
        EI_z: Bending stiffness for deflection along the second axis [N m^2].
            ``None`` means the same as ``EI_y`` (round section).
        GJ: Torsional stiffness [N m^2], optional; stored, not a lumped DOF.
        mass: Lumped mass moved to the tip of the elastic part [kg]. ``None``
            moves the whole link mass there (the paper's model). Must not exceed
            the link's URDF mass; the remainder stays on the rigid root.
        axes: The two local axes (of the link frame) along which the tip deflects,
            in joint order. Default ``("y", "z")`` as in the paper.
        damping_ratio: Structural damping ratio of each deflection [-]; the
            damping coefficient is :math:`c = 2\\zeta\\sqrt{k m}` [N s/m].
        tip: Position of the tip of the elastic part in the link frame [m].
            ``None`` takes the origin of the link's child joint.
    """

    link: str
    length: float
    EI_y: float
    EI_z: float | None = None
    GJ: float | None = None
    mass: float | None = None
    axes: tuple[str, str] = ("y", "z")
    damping_ratio: float = 0.0
    tip: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.link, str) or not self.link:
            raise InvalidSpecError("link", self.link, "a non-empty link name")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("length", check_positive("length", self.length, InvalidSpecError))
        set_("EI_y", check_positive("EI_y", self.EI_y, InvalidSpecError))
        ei_z = self.EI_y if self.EI_z is None else self.EI_z
        set_("EI_z", check_positive("EI_z", ei_z, InvalidSpecError))
        if self.GJ is not None:
            set_("GJ", check_positive("GJ", self.GJ, InvalidSpecError))
        if self.mass is not None:
            set_("mass", check_positive("mass", self.mass, InvalidSpecError))
        set_(
            "damping_ratio",
            check_positive("damping_ratio", self.damping_ratio, InvalidSpecError, allow_zero=True),
        )
        axes = tuple(self.axes) if not isinstance(self.axes, str) else tuple(self.axes.split())
        if len(axes) != 2 or any(a not in _AXES for a in axes) or axes[0] == axes[1]:
            raise InvalidSpecError("axes", self.axes, "two different axes out of 'x', 'y', 'z'")
        set_("axes", axes)
        if self.tip is not None:
            try:
                tip = tuple(float(t) for t in self.tip)
            except (TypeError, ValueError) as exc:
                raise InvalidSpecError("tip", self.tip, "three coordinates [m]") from exc
            if len(tip) != 3 or not all(math.isfinite(t) for t in tip):
                raise InvalidSpecError("tip", self.tip, "three finite coordinates [m]")
            set_("tip", tip)

    @property
    def stiffness(self) -> tuple[float, float]:
        """Spring stiffness along ``axes[0]`` and ``axes[1]``, :math:`3EI/l^3` [N/m]."""
        l3 = self.length**3
        return (3.0 * self.EI_y / l3, 3.0 * self.EI_z / l3)


_FIELD_NAMES = tuple(f.name for f in fields(FlexibleLinkSpec))


def specs_from_dicts(entries: Iterable[Mapping[str, Any]], source: str = "spec") -> list:
    """Build specifications from plain mappings (e.g. parsed TOML tables).

    ``EI`` is accepted as shorthand for ``EI_y = EI_z = EI``. Any other unknown
    key raises :class:`InvalidSpecError` naming it.
    """
    specs = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, Mapping):
            raise InvalidSpecError(f"{source}[{i}]", entry, "a table of link fields")
        data = dict(entry)
        if "EI" in data:
            ei = data.pop("EI")
            if "EI_y" in data or "EI_z" in data:
                raise InvalidSpecError(f"{source}[{i}].EI", ei, "either EI or EI_y/EI_z, not both")
            data["EI_y"] = ei
            data["EI_z"] = ei
        unknown = sorted(set(data) - set(_FIELD_NAMES))
        if unknown:
            raise InvalidSpecError(
                f"{source}[{i}].{unknown[0]}",
                data[unknown[0]],
                f"a known field name (one of {', '.join(_FIELD_NAMES)}, or EI)",
            )
        missing = [k for k in ("link", "length", "EI_y") if k not in data]
        if missing:
            raise InvalidSpecError(f"{source}[{i}].{missing[0]}", None, "a value (field missing)")
        specs.append(FlexibleLinkSpec(**data))
    names = [s.link for s in specs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidSpecError("link", sorted(dup)[0], "each link named once")
    return specs


def load_specs(path: str | Path) -> list:
    """Read flexible-link specifications from a TOML file.

    The file holds one ``[[link]]`` table per flexible link::

        [[link]]
        link = "link3"      # URDF link name
        length = 0.359      # elastic length [m]
        EI = 288.1          # bending stiffness [N m^2] (or EI_y / EI_z)
        GJ = 224.32         # torsional stiffness [N m^2], optional
        mass = 0.7          # lumped tip mass [kg], optional

    Raises:
        InvalidSpecError: unreadable file, unknown top-level key or field, or a
            field with a bad value.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InvalidSpecError("spec file", str(path), "a readable TOML file", str(exc)) from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidSpecError("spec file", str(path), "valid TOML", str(exc)) from exc
    unknown = sorted(set(data) - {"link"})
    if unknown:
        raise InvalidSpecError(unknown[0], data[unknown[0]], "only [[link]] tables at top level")
    links = data.get("link", [])
    if not isinstance(links, list) or not links:
        raise InvalidSpecError("link", links, "one or more [[link]] tables")
    return specs_from_dicts(links, source="link")
