"""The round section of a link's elastic rod: solid (``diameter``) or a tube (``inner_diameter``).

Real links are tubes. A hollow round section of outer diameter :math:`d` and
inner diameter :math:`d_i` (:math:`0 \\le d_i < d`; a solid rod has
:math:`d_i = 0`) has

.. math::

    A = \\frac{\\pi}{4}(d^2 - d_i^2), \\qquad
    I = \\frac{\\pi}{64}(d^4 - d_i^4), \\qquad
    \\rho I_p = \\rho A\\,\\frac{d^2 + d_i^2}{8},

so its rotary inertia per length :math:`\\rho I = \\rho A (d^2 + d_i^2)/16` and
its polar one :math:`\\rho I_p` are those of a solid rod of the same mass whose
radius is the **inertia radius** :math:`r_I = \\tfrac12\\sqrt{d^2 + d_i^2}`
(:func:`inertia_radius`): the link models take :math:`r_I` wherever a solid
rod's radius :math:`d/2` went (:func:`flexarm.links.bodies.uniform_rod`). The
polar moment of area is :math:`J = 2I` for a tube as for a solid rod, so the
default torsional stiffness :math:`GJ = EI/(1 + \\nu)` holds for both.

*Decision:* ``inner_diameter`` rather than a wall thickness: it is in the same
unit and frame as ``diameter`` (the bore of a tube's datasheet), its bounds
are one inequality (:math:`0 \\le d_i < d`), and the formulas above are
symmetric in the two diameters; a wall :math:`t` is ``inner_diameter = d - 2t``.
"""

from __future__ import annotations

import math
import warnings

from .exceptions import FlexarmWarning, InvalidSpecError

__all__ = [
    "check_beam_rod",
    "check_section",
    "inertia_radius",
    "section_area",
    "steel_bending_stiffness",
]

#: Why each beam model needs rod data.
_ROD_NEEDED = {
    "beam": "the rod's own mass",
    "beam2": "slope inertia",
    "beam2c": "slope inertia",
}


def check_beam_rod(spec) -> None:
    """A beam model (``beam``, ``beam2``, ``beam2c``) with rod data (a diameter or ``mass_per_length``).

    Raises:
        InvalidSpecError: naming ``mass_per_length``: without rod data the rod
            would be massless with all of the mass at the tip, another model.
    """
    if spec.model in _ROD_NEEDED and spec.rod_mass_per_length == 0.0:
        raise InvalidSpecError(
            "mass_per_length",
            None,
            f"rod data (diameter or mass_per_length) for the {spec.model!r} model "
            f"({_ROD_NEEDED[spec.model]})",
            "without it the rod would be massless with all of the mass at the tip, "
            "which is not the documented model",
        )


def section_area(diameter: float | None, inner_diameter: float | None = None) -> float:
    """:math:`A = \\pi (d^2 - d_i^2)/4` [m^2] (0 without a diameter)."""
    if diameter is None:
        return 0.0
    if not inner_diameter:
        return math.pi * diameter**2 / 4.0  # a solid rod, as it always was
    return math.pi * (diameter**2 - inner_diameter**2) / 4.0


def inertia_radius(diameter: float | None, inner_diameter: float | None = None) -> float:
    """:math:`r_I = \\sqrt{d^2 + d_i^2}/2` [m]: the section's rotary and polar inertia per mass."""
    if diameter is None:
        return 0.0
    if not inner_diameter:
        return 0.5 * diameter  # a solid rod: its radius, as written
    return 0.5 * math.sqrt(diameter**2 + inner_diameter**2)


def steel_bending_stiffness(
    diameter: float, inner_diameter: float | None, youngs_modulus: float
) -> float:
    """:math:`E I = E \\pi (d^4 - d_i^4)/64` [N m^2] of the section in a material of modulus E [Pa]."""
    return youngs_modulus * math.pi * (diameter**4 - (inner_diameter or 0.0) ** 4) / 64.0


def check_section(spec, youngs_modulus: float) -> None:
    """The tube's bore inside the rod, and a warning when EI is 10x off the section's in steel.

    Args:
        spec: The :class:`~flexarm.spec.FlexibleLinkSpec` being checked.
        youngs_modulus: Steel's [Pa] (the warning's reference).

    Raises:
        InvalidSpecError: ``inner_diameter`` without a ``diameter``, or not in
            ``[0, diameter)``.
    """
    d, d_i = spec.diameter, spec.inner_diameter
    if d_i is not None:
        if d is None:
            raise InvalidSpecError(
                "inner_diameter", d_i, "a diameter to go with it (the tube's outer diameter) [m]"
            )
        if not 0.0 <= d_i < d:
            raise InvalidSpecError(
                "inner_diameter", d_i, f"a bore in [0, diameter = {d:g}) m (a tube's wall > 0)"
            )
    if d is None:
        return
    ei = steel_bending_stiffness(d, d_i, youngs_modulus)
    section = f"a steel rod of diameter {d:g} m" if not d_i else f"a steel tube {d:g}/{d_i:g} m"
    for name in ("EI_y", "EI_z"):
        ratio = getattr(spec, name) / ei
        if not 0.1 <= ratio <= 10.0:
            warnings.warn(
                f"link {spec.link!r}: {name} = {getattr(spec, name):g} N m^2 is "
                f"{ratio:.3g} x the EI of {section} ({ei:.4g} N m^2); check the units",
                FlexarmWarning,
                stacklevel=5,
            )
            break
