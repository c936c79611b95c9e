"""The free parameters of a calibration: their names, nominal values, bounds and effect.

``flexarm identify --free`` names them, comma-separated:

* ``<link>.EI``: the link's bending stiffness, both bending axes scaled together
  [N m^2] (reported as ``EI_y``; ``EI_z`` keeps its nominal ratio to it);
* ``<link>.GJ``: its torsional stiffness [N m^2] (nominal: the spec's ``GJ``, or
  its default :math:`EI/(1+\\nu)`; held at that value when only ``EI`` is free);
* ``<link>.damping_ratio``: its structural damping ratio [-];
* ``payload.mass``: the mass of a point payload [kg] placed by ``--payload``
  (nominal 0 unless the spec's ``[payload]`` gives one).

Every parameter is bounded to physical values (:data:`RANGES`): a stiffness
within a factor of :data:`STIFFNESS_RANGE` of its nominal value, a damping ratio
in :math:`[0, 0.5]`, a payload up to :data:`PAYLOAD_RANGE` times the arm's mass.
The fit works on :math:`x_j = p_j / s_j` with the scale :math:`s_j` the nominal
value (a payload of nominal 0: a tenth of the arm's mass).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInputError
from ..payload import Payload
from ..spec import FlexibleLinkSpec

__all__ = [
    "FIELDS",
    "PAYLOAD_RANGE",
    "STIFFNESS_RANGE",
    "FreeParameter",
    "Payload",
    "apply_parameters",
    "parse_free",
]

#: The fields of a link a calibration may free, with their units.
FIELDS = {"EI": "N m^2", "GJ": "N m^2", "damping_ratio": "-"}
#: A stiffness is bounded to [nominal / range, nominal * range].
STIFFNESS_RANGE = 20.0
#: A payload's mass is bounded to [0, range * the arm's mass].
PAYLOAD_RANGE = 10.0
#: Upper bound of a structural damping ratio [-].
MAX_DAMPING_RATIO = 0.5


@dataclass(frozen=True)
class FreeParameter:
    """One parameter a calibration may change.

    Attributes:
        name: As given to ``--free`` (``link3.EI``, ``payload.mass``).
        owner: The link's name, or ``"payload"``.
        field: ``EI``, ``GJ``, ``damping_ratio`` or ``mass``.
        nominal: The spec's value [SI unit of the field].
        lower: Smallest physical value.
        upper: Largest physical value.
        scale: The fit's unit of this parameter (:math:`s_j`).
        unit: The unit, for the report.
    """

    name: str
    owner: str
    field: str
    nominal: float
    lower: float
    upper: float
    scale: float
    unit: str


def parse_free(
    names, specs: Sequence[FlexibleLinkSpec], payload: Payload | None, arm_mass: float
) -> tuple[FreeParameter, ...]:
    """The :class:`FreeParameter` of each name (a comma-separated string or a sequence).

    Args:
        names: ``"link3.EI,link5.GJ,payload.mass"`` or the same as a list.
        specs: The arm's flexible links (nominal values).
        payload: The payload, needed for ``payload.mass``.
        arm_mass: The arm's total mass [kg] (the payload's bounds and scale).

    Raises:
        InvalidInputError: an unknown or repeated name (field ``free``), a link the
            spec lacks, ``payload.mass`` without a payload.
    """
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",")]
    names = list(names)
    if not names or any(not isinstance(n, str) or not n for n in names):
        raise InvalidInputError("free", names, "parameter names: <link>.EI, <link>.GJ, ...")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InvalidInputError("free", dup[0], "each parameter named once")
    links = {s.link: s for s in specs}
    return tuple(_parameter(n, links, payload, arm_mass) for n in names)


def _parameter(name: str, links: dict, payload, arm_mass: float) -> FreeParameter:
    owner, _, field = name.rpartition(".")
    known = [f"{link}.{f}" for link in links for f in FIELDS] + ["payload.mass"]
    if owner == "payload" and field == "mass":
        if payload is None:
            raise InvalidInputError(
                "free",
                name,
                "a payload to weigh",
                "give --payload FRAME:X,Y,Z or a [payload] table",
            )
        scale = payload.mass if payload.mass > 0 else 0.1 * arm_mass
        upper = PAYLOAD_RANGE * arm_mass
        return FreeParameter(name, "payload", "mass", payload.mass, 0.0, upper, scale, "kg")
    if owner not in links or field not in FIELDS:
        import difflib

        close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
        hint = f"did you mean {', '.join(close)}?" if close else ""
        raise InvalidInputError("free", name, f"one of {', '.join(known)}", hint)
    spec = links[owner]
    if field == "damping_ratio":
        nominal = spec.damping_ratio
        return FreeParameter(name, owner, field, nominal, 0.0, MAX_DAMPING_RATIO, 0.02, "-")
    nominal = spec.EI_y if field == "EI" else spec.torsional_stiffness
    lo, hi = nominal / STIFFNESS_RANGE, nominal * STIFFNESS_RANGE
    return FreeParameter(name, owner, field, nominal, lo, hi, nominal, FIELDS[field])


def apply_parameters(
    specs: Sequence[FlexibleLinkSpec],
    payload: Payload | None,
    free: Sequence[FreeParameter],
    values,
) -> tuple[list[FlexibleLinkSpec], Payload | None]:
    """The specs and payload with the free parameters at ``values`` [their units].

    ``GJ`` is written out explicitly (its default follows ``EI``; a calibration
    keeps it where it was unless it is free itself).
    """
    out = {s.link: s for s in specs}
    for s in specs:
        out[s.link] = dataclasses.replace(s, GJ=s.torsional_stiffness)
    for p, v in zip(free, np.asarray(values, dtype=float), strict=True):
        if p.owner == "payload":
            payload = dataclasses.replace(payload, mass=float(v))
            continue
        s = out[p.owner]
        if p.field == "EI":
            ratio = s.EI_z / s.EI_y
            out[p.owner] = dataclasses.replace(s, EI_y=float(v), EI_z=float(v) * ratio)
        elif p.field == "GJ":
            out[p.owner] = dataclasses.replace(s, GJ=float(v))
        else:
            out[p.owner] = dataclasses.replace(s, damping_ratio=float(v))
    return [out[s.link] for s in specs], payload
