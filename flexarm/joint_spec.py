"""Specification of one flexible joint: the gear's elasticity between motor and link.

The classic flexible-joint model (Spong 1987): a motor of inertia :math:`J_m`
turns the motor side :math:`\\theta`, a torsional spring of stiffness :math:`k`
[N m/rad] (a translational one [N/m] for a prismatic joint) and damping
:math:`c` [N m s/rad] carries the link side :math:`\\theta + e`,

.. math::

    J_m \\ddot\\theta = \\tau + k e + c\\dot e, \\qquad
    \\tau_{spring} = -k e - c \\dot e .

A spec file holds, beside its ``[[link]]`` tables, one ``[[joint]]`` table per
flexible joint (:func:`load_arm_spec`)::

    [[joint]]
    joint = "joint2"          # URDF name of an actuated joint
    stiffness = 2000.0        # [N m/rad] (revolute) or [N/m] (prismatic)
    damping = 0.5             # [N m s/rad], default 0
    rotor_inertia = 3e-3      # reflected to the joint side G_r^2 J_m [kg m^2], optional

:func:`flexarm.make_flexible` writes each one into the URDF
(:mod:`flexarm.flexible_joints`): the actuated joint becomes the motor side, a
body carries the rotor inertia, and a passive spring joint of the same axis
carries the link. Without ``rotor_inertia`` the motor side's inertia is the
servo's armature :math:`G_r^2 J_m` (``model.armature``); a model whose motor
side has neither is refused when it is built
(:meth:`flexarm.model.FlexibleModel.from_urdf`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, NamedTuple

from .exceptions import InvalidSpecError
from .input_checks import check_positive
from .spec import FlexibleLinkSpec, link_specs
from .spec_file import read_spec_file

__all__ = [
    "ArmSpec",
    "FlexibleJointSpec",
    "joint_specs_from_dicts",
    "load_arm_spec",
]


@dataclass(frozen=True)
class FlexibleJointSpec:
    """One flexible joint of a rigid-arm URDF.

    Attributes:
        joint: Name of the URDF joint to make flexible: an actuated (revolute or
            prismatic, not continuous, not mimic) joint. It keeps its name, axis,
            origin and limits and becomes the motor side.
        stiffness: Spring stiffness between the motor and the link side
            [N m/rad] (revolute) or [N/m] (prismatic); > 0.
        damping: Damping of the spring [N m s/rad] or [N s/m] (default 0).
        rotor_inertia: Motor inertia reflected to the joint side, :math:`G_r^2 J_m`
            [kg m^2] (revolute; a thin disk on the axis, the transverse moments
            half of it, no mass) or the reflected mass [kg] (prismatic). ``None``
            (default): the motor side's inertia is the servo's armature
            (``[servo]``'s ``gear_ratio`` and ``rotor_inertia``).
    """

    joint: str
    stiffness: float
    damping: float = 0.0
    rotor_inertia: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.joint, str) or not self.joint:
            raise InvalidSpecError("joint", self.joint, "a non-empty joint name")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("stiffness", check_positive("stiffness", self.stiffness, InvalidSpecError))
        set_("damping", check_positive("damping", self.damping, InvalidSpecError, allow_zero=True))
        if self.rotor_inertia is not None:
            set_(
                "rotor_inertia",
                check_positive("rotor_inertia", self.rotor_inertia, InvalidSpecError),
            )


_FIELD_NAMES = tuple(f.name for f in fields(FlexibleJointSpec))


class ArmSpec(NamedTuple):
    """What a spec file makes flexible: its links and its joints.

    Attributes:
        links: The ``[[link]]`` tables.
        joints: The ``[[joint]]`` tables.
    """

    links: tuple[FlexibleLinkSpec, ...]
    joints: tuple[FlexibleJointSpec, ...]


def joint_specs_from_dicts(
    entries: Iterable[Mapping[str, Any]], source: str = "joint"
) -> list[FlexibleJointSpec]:
    """Flexible-joint specifications from plain mappings (e.g. parsed ``[[joint]]`` tables).

    Raises:
        InvalidSpecError: a table that is no mapping, an unknown or missing key,
            a bad value (field ``<source>[i].<key>``), or a joint named twice.
    """
    if isinstance(entries, Mapping | str | bytes) or not isinstance(entries, Iterable):
        raise InvalidSpecError(source, entries, "[[joint]] tables")
    specs = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, Mapping):
            raise InvalidSpecError(f"{source}[{i}]", entry, "a table of joint fields")
        unknown = sorted(set(entry) - set(_FIELD_NAMES))
        if unknown:
            raise InvalidSpecError(
                f"{source}[{i}].{unknown[0]}",
                entry[unknown[0]],
                f"a known field name (one of {', '.join(_FIELD_NAMES)})",
            )
        missing = [k for k in ("joint", "stiffness") if k not in entry]
        if missing:
            raise InvalidSpecError(f"{source}[{i}].{missing[0]}", None, "a value (field missing)")
        try:
            specs.append(FlexibleJointSpec(**entry))
        except InvalidSpecError as exc:
            raise InvalidSpecError(
                f"{source}[{i}].{exc.field}", exc.value, exc.expected, exc.detail
            ) from exc
    names = [s.joint for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InvalidSpecError(
            f"{source}[{names.index(dup[0])}].joint", dup[0], "each joint named once"
        )
    return specs


def load_arm_spec(
    path: str | Path,
    model: str | None = None,
    segments: int | None = None,
    torsion: bool | None = None,
) -> ArmSpec:
    """Read a spec file's ``[[link]]`` and ``[[joint]]`` tables (see the module docstring).

    :func:`flexarm.spec.load_specs` reads the same file for a caller that wants
    its links only; ``make-flexible``, a configuration's ``[[arm]] spec = ...``
    and :func:`flexarm.make_flexible` use this one, so the joints are never
    dropped where they matter.

    Args:
        path: The TOML file.
        model: If given, overrides every link's model (``--model``).
        segments: If given, overrides every link's ``segments``.
        torsion: If given, overrides every link's ``torsion``.

    Raises:
        InvalidSpecError: unreadable file, unknown key, bad value (``link[i].<key>``,
            ``joint[i].<key>``), or a file with neither table.
    """
    data = read_spec_file(path)
    links = link_specs(data, model, segments, torsion) if "link" in data else []
    joints = joint_specs_from_dicts(data.get("joint", []), source="joint")
    return ArmSpec(tuple(links), tuple(joints))
