"""The arm ``flexarm validate`` validates: ADAM's, or any arm named by its URDF and spec.

A :class:`ValidatedArm` is what the sections of :mod:`~flexarm.control.link_accuracy.rows`
need of an arm: its flexible links as clamped-link stations (each with the mass
of its elastic part), its postures by name, and how to build it in a link
variant and put a model of it at a posture. :func:`adam_validated_arm` is the
ADAM arm of :mod:`flexarm.adam.arm` at the straight posture and the experiment's
(``flexarm validate`` without an argument); :func:`validated_arms` groups
:class:`~flexarm.one_arm.OneArm` descriptions (one arm of ``URDF --spec SPEC``, or
the arms of a pair configuration) by URDF and links, each group one arm at the
postures of its members.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flexarm.adam.arm import adam_arm_model, adam_arm_specs
from flexarm.adam.params import PARAMS, AdamParams
from flexarm.control.link_accuracy.variants import LinkVariant, as_variant
from flexarm.exceptions import InvalidInputError, InvalidSpecError
from flexarm.model import FlexibleModel
from flexarm.one_arm import OneArm
from flexarm.spec import FlexibleLinkSpec

__all__ = ["POSTURE_DIGITS", "ValidatedArm", "adam_validated_arm", "validated_arms"]

#: Postures of a group equal to this many decimals [rad or m] are validated once.
POSTURE_DIGITS = 9


@dataclass(frozen=True, eq=False)
class ValidatedArm:
    """An arm under validation.

    Attributes:
        label: How the report names it (``"ADAM arm"``, ``"ur5_robot.urdf"``).
        stations: Its flexible links, each with the mass of its elastic part [kg].
        postures: ``((name, posture), ...)``: what ``place`` takes, by name.
        build: A model of the arm in a :class:`LinkVariant`.
        place: ``place(fm, posture) -> q``: a model at a posture, deflections 0 [rad, m].
    """

    label: str
    stations: tuple[FlexibleLinkSpec, ...]
    postures: tuple[tuple[str, object], ...]
    build: Callable[[LinkVariant], FlexibleModel]
    place: Callable[[FlexibleModel, object], np.ndarray]

    def model(self, variant) -> FlexibleModel:
        """The arm in link variant ``variant``."""
        return self.build(as_variant(variant))

    def configuration(self, fm: FlexibleModel, name: str) -> np.ndarray:
        """``fm`` at the posture ``name`` (deflections 0) [rad, m]."""
        return self.place(fm, dict(self.postures)[name])

    def unbuildable(self, variant) -> str:
        """Why the arm cannot be built in ``variant`` (``""``: it can)."""
        v = as_variant(variant)
        for spec in self.stations:
            try:
                dataclasses.replace(spec, model=v.model, segments=v.segments, torsion=v.torsion)
            except InvalidSpecError as exc:
                return f"link {spec.link!r}: {exc}"
        return ""


def adam_validated_arm(params: AdamParams = PARAMS) -> ValidatedArm:
    """One ADAM arm (links 3 and 5), straight (joints at 0) and at the experiment's posture."""

    def build(v: LinkVariant) -> FlexibleModel:
        return adam_arm_model(params, model=v.model, segments=v.segments, torsion=v.torsion)

    def place(fm: FlexibleModel, theta) -> np.ndarray:
        q = fm.neutral()
        q[fm.theta_idx_v] = theta
        return q

    postures = (("straight", np.zeros(3)), ("posture", np.asarray(params.value("posture_arm1"))))
    stations = tuple(adam_arm_specs(params, model="precise"))
    return ValidatedArm("ADAM arm", stations, postures, build, place)


def _key(arm: OneArm) -> tuple:
    return (str(arm.urdf), arm.links, arm.locked, arm.gravity)


def _group(arms: Sequence[OneArm], label: str) -> ValidatedArm:
    """One :class:`ValidatedArm` of arms that share URDF, links, locked joints and gravity."""
    first = arms[0]
    keys = [tuple(sorted((k, round(v, POSTURE_DIGITS)) for k, v in a.posture)) for a in arms]
    postures, seen = [], set()
    for arm, key in zip(arms, keys, strict=True):
        if key in seen:
            continue
        seen.add(key)
        name = arm.posture_name if arm.posture else "neutral"
        if len(set(keys)) > 1:
            name = f"{arm.label.split(' of ')[0]} {name}"
        postures.append((name, dict(arm.posture)))

    def build(v: LinkVariant) -> FlexibleModel:
        return first.model(v.model, v.segments, v.torsion)

    def place(fm: FlexibleModel, posture) -> np.ndarray:
        return first.configuration(fm, posture)

    return ValidatedArm(label, tuple(first.station_specs()), tuple(postures), build, place)


def validated_arms(arms: OneArm | Sequence[OneArm]) -> list[ValidatedArm]:
    """The arms to validate: one per distinct URDF and links, at each member's posture.

    Args:
        arms: One arm, or the arms of a pair (:func:`flexarm.control.config.arms.pair_arms`).

    Raises:
        InvalidInputError: no arm given, or not :class:`~flexarm.one_arm.OneArm` descriptions.
    """
    arms = (arms,) if isinstance(arms, OneArm) else tuple(arms)
    if not arms or not all(isinstance(a, OneArm) for a in arms):
        raise InvalidInputError("arms", arms, "one or more OneArm descriptions")
    groups: dict[tuple, list[OneArm]] = {}
    for arm in arms:
        groups.setdefault(_key(arm), []).append(arm)
    out = []
    for members in groups.values():
        if len(members) == 1:
            label = members[0].label
        else:
            numbers = [m.label.split(" of ")[0].removeprefix("arm ") for m in members]
            source = members[0].label.split(" of ")[-1]
            label = f"arms {' and '.join(numbers)} of {source}"
        out.append(_group(members, label))
    return out
