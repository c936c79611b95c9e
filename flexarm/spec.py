"""Specification of one flexible link (the paper's Fig. 5 lumped model).

A flexible link is modelled as in Konno & Uchiyama (1996) and section 5.2 of the
reference paper: its elastic part of length :math:`l` is a massless spring, the
lumped mass sits at the tip of the elastic part, and each bending direction is a
passive prismatic joint with the cantilever stiffness

.. math::

    k = \\frac{3\\,EI}{l^3} \\quad [\\mathrm{N/m}].

Torsion (``GJ``) is not a degree of freedom of the paper's model: its ``e``
vector holds only the two bending deflections of each link. ``precise`` always
twists, and ``torsion = true`` gives ``beam``, ``beam2`` and ``beam2c`` links a
twist joint (:mod:`flexarm.links.twist`).

Beyond the paper, a link may choose a finer **link model** (``model``, see
:mod:`flexarm.links`): ``"paper"`` (the default, above), ``"beam"`` (two
coordinates, cantilever-consistent tip slope), ``"beam2"`` (four coordinates,
deflection and slope per plane), ``"beam2c"`` (the same stiffness on a chord,
:mod:`flexarm.links.chord`) or ``"precise"`` (``segments`` rigid segments
joined by bending and twisting revolute springs). The beam models use the rod
data: ``diameter`` [m] with ``density`` [kg/m^3], or ``mass_per_length``
[kg/m]; the rod's own mass :math:`\\rho A l` is then distributed along the
link and the rest of ``mass`` is a point mass at the elastic tip.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .exceptions import InvalidSpecError
from .input_checks import MAX_MAGNITUDE, check_integer, check_positive, guard_keywords
from .rod_section import check_beam_rod, check_section, inertia_radius, section_area
from .sizes import MAX_SEGMENTS
from .spec_file import SPEC_DEFAULT_KEYS, read_spec_file

__all__ = [
    "DEFAULT_DENSITY",
    "LINK_MODELS",
    "STEEL_YOUNGS_MODULUS",
    "TORSION_MODELS",
    "FlexibleLinkSpec",
    "link_specs",
    "load_specs",
    "specs_from_dicts",
]

_AXES = ("x", "y", "z")

#: The link models (see :mod:`flexarm.links`).
LINK_MODELS = ("paper", "beam", "beam2", "beam2c", "precise")

#: The link models that take ``torsion = true`` (``precise`` always twists).
TORSION_MODELS = ("beam", "beam2", "beam2c")

#: Rod density when only a diameter is given [kg/m^3]: steel. An assumption
#: (ADAM's links are SUP-6 spring steel, Table 1, whose density is that of steel).
DEFAULT_DENSITY = 7850.0

#: Range of the elastic length [m]: below 0.1 mm ``3EI/l^3`` leaves any
#: physical range (and underflows for tiny ``l``); above 1 km no arm is meant.
MIN_LENGTH = 1e-4
MAX_LENGTH = 1e3

#: Young's modulus of steel [Pa], only used to warn when a diameter and an EI
#: disagree by more than 10x (a likely unit slip).
STEEL_YOUNGS_MODULUS = 206e9

#: Largest structural damping ratio of a link [-] (the message says why).
MAX_DAMPING_RATIO = 10.0


def rod_heavier_detail(link: str) -> str:
    """Why a rod heavier than its link is refused, and the ways out."""
    return (
        f"link {link!r}: the rod is heavier than the link; a tube (inner_diameter) or the "
        "rod's own mass_per_length [kg/m] makes it lighter"
    )


@guard_keywords(error=InvalidSpecError)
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
            in joint order. ``None`` (default) takes the two coordinate axes
            perpendicular to the link's direction (the line from the link frame
            to the split point): ``("y", "z")`` for a link along x, as in the paper.
        damping_ratio: Structural damping ratio of each deflection [-]; the
            damping coefficient is :math:`c = 2\\zeta\\sqrt{k m}` [N s/m].
        tip: Position of the tip of the elastic part in the link frame [m].
            ``None`` takes the origin of the link's child joint.
        model: Link model, one of :data:`LINK_MODELS` (default ``"paper"``).
        segments: Number of rigid segments of the ``"precise"`` model (an
            integer >= 1, default 10); ignored by the other models.
        diameter: Outer diameter of the round elastic rod [m], optional.
        density: Density of the rod [kg/m^3]; default :data:`DEFAULT_DENSITY`
            when ``diameter`` is given.
        mass_per_length: Mass of the rod per length [kg/m]; overrides
            ``density`` (``diameter`` then only sets the rotary inertia).
        torsion: Give a ``"beam"``, ``"beam2"`` or ``"beam2c"`` link a twist coordinate: a
            passive revolute joint about the link axis at the elastic tip,
            stiffness :math:`GJ/l` [N m/rad] (default ``False``; needs
            ``diameter`` for the rod's polar inertia). ``"precise"`` always
            twists; ``"paper"`` has no twist coordinate.
        inner_diameter: Bore of a tube [m] (``0 <= inner_diameter < diameter``;
            ``None``: a solid rod). Sets the rod's mass (with ``density``), its
            rotary and polar inertia (:mod:`flexarm.rod_section`).
    """

    link: str
    length: float
    EI_y: float
    EI_z: float | None = None
    GJ: float | None = None
    mass: float | None = None
    axes: tuple[str, str] | None = None
    damping_ratio: float = 0.0
    tip: tuple[float, float, float] | None = None
    model: str = "paper"
    segments: int = 10
    diameter: float | None = None
    density: float | None = None
    mass_per_length: float | None = None
    torsion: bool = False
    inner_diameter: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.link, str) or not self.link:
            raise InvalidSpecError("link", self.link, "a non-empty link name")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        length = check_positive("length", self.length, InvalidSpecError, high=MAX_LENGTH)
        if length < MIN_LENGTH:
            raise InvalidSpecError("length", self.length, f"a length >= {MIN_LENGTH:g} m")
        set_("length", length)
        set_("EI_y", check_positive("EI_y", self.EI_y, InvalidSpecError))
        ei_z = self.EI_y if self.EI_z is None else self.EI_z
        set_("EI_z", check_positive("EI_z", ei_z, InvalidSpecError))
        if self.GJ is not None:
            set_("GJ", check_positive("GJ", self.GJ, InvalidSpecError))
        if self.mass is not None:
            set_("mass", check_positive("mass", self.mass, InvalidSpecError))
        zeta = check_positive(
            "damping_ratio", self.damping_ratio, InvalidSpecError, allow_zero=True
        )
        if zeta > MAX_DAMPING_RATIO:
            raise InvalidSpecError(
                "damping_ratio",
                self.damping_ratio,
                f"a structural damping ratio at most {MAX_DAMPING_RATIO:g} [-]",
                "metal links damp 0.001-0.05, 1 is critical; above 10 a spring is a dashpot",
            )
        set_("damping_ratio", zeta)
        if self.axes is not None:
            axes = self.axes
            if isinstance(axes, str):
                axes = axes.split()
            try:
                axes = tuple(axes)
            except TypeError as exc:
                raise InvalidSpecError(
                    "axes", self.axes, "two different axes out of 'x', 'y', 'z'"
                ) from exc
            if len(axes) != 2 or any(a not in _AXES for a in axes) or axes[0] == axes[1]:
                raise InvalidSpecError("axes", self.axes, "two different axes out of 'x', 'y', 'z'")
            set_("axes", axes)
        self._check_rod(set_)
        for name, k in zip(("EI_y", "EI_z"), self.stiffness, strict=True):
            if not k <= MAX_MAGNITUDE:
                raise InvalidSpecError(
                    name,
                    getattr(self, name),
                    f"a stiffness 3 {name}/length^3 <= {MAX_MAGNITUDE:g} N/m",
                    f"got {k:.3g} N/m with length = {self.length:g} m",
                )
        if self.tip is not None:
            try:
                tip = tuple(float(t) for t in self.tip)
            except (TypeError, ValueError) as exc:
                raise InvalidSpecError("tip", self.tip, "three coordinates [m]") from exc
            if len(tip) != 3 or not all(math.isfinite(t) for t in tip):
                raise InvalidSpecError("tip", self.tip, "three finite coordinates [m]")
            set_("tip", tip)

    def _check_rod(self, set_) -> None:
        if self.model not in LINK_MODELS:
            raise InvalidSpecError("model", self.model, f"one of {', '.join(LINK_MODELS)}")
        set_(
            "segments", check_integer("segments", self.segments, 1, MAX_SEGMENTS, InvalidSpecError)
        )
        for name in ("diameter", "density", "mass_per_length"):
            if getattr(self, name) is not None:
                set_(name, check_positive(name, getattr(self, name), InvalidSpecError))
        if self.inner_diameter is not None:
            bore = check_positive("inner_diameter", self.inner_diameter, InvalidSpecError, True)
            set_("inner_diameter", bore)
        if self.density is not None and self.diameter is None:
            raise InvalidSpecError("density", self.density, "a diameter to go with it [m]")
        check_section(self, STEEL_YOUNGS_MODULUS)
        if self.mass is not None and self.rod_mass > self.mass * (1.0 + 1e-12):
            raise InvalidSpecError(
                "mass",
                self.mass,
                f"at least the rod's own mass {self.rod_mass:.6g} kg [kg]",
                rod_heavier_detail(self.link),
            )
        if self.model == "precise" and self.diameter is None:
            raise InvalidSpecError(
                "diameter", None, "a rod diameter [m] for the 'precise' model (rotary inertia)"
            )
        self._check_torsion()
        check_beam_rod(self)

    def _check_torsion(self) -> None:
        if not isinstance(self.torsion, bool):
            raise InvalidSpecError("torsion", self.torsion, "true or false")
        if not self.torsion or self.model == "precise":
            return
        if self.model not in TORSION_MODELS:
            raise InvalidSpecError(
                "torsion",
                self.torsion,
                f"false for the {self.model!r} model (a twist coordinate exists for "
                f"{' and '.join(repr(m) for m in TORSION_MODELS)}; 'precise' always twists)",
            )
        if self.diameter is None:
            raise InvalidSpecError(
                "diameter", None, "a rod diameter [m] for torsion = true (polar inertia)"
            )

    @property
    def twists(self) -> bool:
        """Whether the link model has a twist coordinate (``precise``, or ``torsion``)."""
        return self.model == "precise" or (self.torsion and self.model in TORSION_MODELS)

    @property
    def section_area(self) -> float:
        """Cross-section area :math:`\\pi (d^2 - d_i^2)/4` [m^2] (0 without a diameter)."""
        return section_area(self.diameter, self.inner_diameter)

    @property
    def inertia_radius(self) -> float:
        """Radius of the solid rod of the same section inertia per mass [m] (0 without a diameter).

        :math:`\\sqrt{d^2 + d_i^2}/2`: :math:`d/2` for a solid rod
        (:func:`flexarm.rod_section.inertia_radius`).
        """
        return inertia_radius(self.diameter, self.inner_diameter)

    @property
    def rod_mass_per_length(self) -> float:
        """Rod mass per length :math:`\\rho A` [kg/m] (0 without rod data: a massless spring)."""
        if self.mass_per_length is not None:
            return self.mass_per_length
        if self.diameter is None:
            return 0.0
        rho = DEFAULT_DENSITY if self.density is None else self.density
        return rho * self.section_area

    @property
    def rod_mass(self) -> float:
        """Mass of the elastic rod :math:`\\rho A l` [kg]."""
        return self.rod_mass_per_length * self.length

    @property
    def torsional_stiffness(self) -> float:
        """``GJ`` [N m^2]; without it, :math:`EI/(1+\\nu)` with :math:`\\nu = 0.3`.

        For a round section, solid or a tube, :math:`J = 2I` and
        :math:`G = E/(2(1+\\nu))`, so :math:`GJ = EI/(1+\\nu)`; Poisson's ratio
        0.3 (steel) is an assumption.
        """
        return self.GJ if self.GJ is not None else min(self.EI_y, self.EI_z) / 1.3

    @property
    def stiffness(self) -> tuple[float, float]:
        """Spring stiffness along ``axes[0]`` and ``axes[1]``, :math:`3EI/l^3` [N/m]."""
        l3 = self.length**3
        return (3.0 * self.EI_y / l3, 3.0 * self.EI_z / l3)


_FIELD_NAMES = tuple(f.name for f in fields(FlexibleLinkSpec))
_DEFAULT_KEYS = SPEC_DEFAULT_KEYS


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
        try:
            specs.append(FlexibleLinkSpec(**data))
        except InvalidSpecError as exc:
            if exc.field.startswith(source):
                raise
            field = "EI" if "EI" in entry and exc.field in ("EI_y", "EI_z") else exc.field
            raise InvalidSpecError(
                f"{source}[{i}].{field}", exc.value, exc.expected, exc.detail
            ) from exc
    names = [s.link for s in specs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidSpecError("link", sorted(dup)[0], "each link named once")
    return specs


def load_specs(
    path: str | Path,
    model: str | None = None,
    segments: int | None = None,
    torsion: bool | None = None,
) -> list:
    """Read flexible-link specifications from a TOML file.

    The file holds optional top-level ``model``, ``segments`` and ``torsion``
    keys (defaults for every link) and one ``[[link]]`` table per flexible link::

        model = "beam"      # optional: paper (default), beam, beam2, beam2c, precise
        torsion = true      # optional: a twist coordinate for beam / beam2 / beam2c

        [[link]]
        link = "link3"      # URDF link name
        length = 0.359      # elastic length [m]
        EI = 288.1          # bending stiffness [N m^2] (or EI_y / EI_z)
        GJ = 224.32         # torsional stiffness [N m^2], optional
        mass = 0.7          # lumped tip mass [kg], optional
        diameter = 0.013    # rod diameter [m], optional (beam models)

    Its ``[[joint]]`` tables, if any, are read by :func:`flexarm.joint_spec.load_arm_spec`.

    Args:
        path: The TOML file.
        model: If given, overrides every link's model (the ``--model`` option).
        segments: If given, overrides every link's ``segments``.
        torsion: If given, overrides every link's ``torsion`` (the ``--torsion`` option).

    Raises:
        InvalidSpecError: unreadable file, unknown top-level key or field, or a
            field with a bad value.
    """
    data = read_spec_file(path)
    if "link" not in data:
        raise InvalidSpecError("link", None, "one or more [[link]] tables")
    return link_specs(data, model, segments, torsion)


def link_specs(
    data: Mapping, model: str | None, segments: int | None, torsion: bool | None
) -> list:
    """The ``[[link]]`` tables of a spec file's data, with its defaults and the overrides."""
    links = data.get("link", [])
    if not isinstance(links, list) or not links:
        raise InvalidSpecError("link", links, "one or more [[link]] tables")
    defaults = {k: data[k] for k in _DEFAULT_KEYS if k in data}
    given = (("model", model), ("segments", segments), ("torsion", torsion))
    overrides = {k: v for k, v in given if v is not None}
    entries = [{**defaults, **e, **overrides} if isinstance(e, Mapping) else e for e in links]
    return specs_from_dicts(entries, source="link")
