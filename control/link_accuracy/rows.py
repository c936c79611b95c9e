"""The rows of ``flexarm validate``: clamped links, the arm's modes, and each model's cost.

Three sections, on a :class:`~flexarm.control.link_accuracy.subject.ValidatedArm`
(ADAM's by default), for the link variants of
:data:`~flexarm.control.link_accuracy.variants.MODELS`:

1. **Single clamped links** (:func:`single_link_rows`): each flexible link alone,
   clamped at the root of its elastic part (:mod:`flexarm.clamped_link`), against
   the Euler–Bernoulli closed forms: first bending frequency, tip deflection under
   10 N against :math:`Fl^3/3EI`, gravity sag, tip twist under 1 N m against
   :math:`Tl/GJ` and the first torsion frequency. A model without a twist
   coordinate has no tip twist or torsion frequency: value and error NaN (not a
   -100 % error).
2. **The arm with its joints locked** (:func:`arm_rows`), at each of its postures
   at gravity equilibrium: the first four modes of the reference (``precise``
   N = 20), each paired with the mode of the same character in every model
   (:func:`flexarm.modes.match_modes`: strain-energy shares per link, in-plane,
   out-of-plane, twist), not with the mode of the same rank. Rows ``f<k>``: the
   paired mode's frequency against the reference's; ``f<k> overlap``: how alike
   their characters are (1: the same split); ``f<k> <link> <kind>``: the paired
   mode's strain-energy share against the reference's, for the reference's shares
   of 5 % and more.
3. **Cost** (:func:`cost_rows`): the size of the arm's model ``nv`` and the time of
   one forward-dynamics evaluation (Pinocchio's ABA on the arm, best of five
   blocks) [s]; their ``reference`` is the ``paper`` model's and their ``error``
   NaN (a cost is no error).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from flexarm.adam.params import AdamParams
from flexarm.clamped_link import clamped_link_model, clamped_link_reference, clamped_link_response
from flexarm.control.link_accuracy.subject import ValidatedArm, adam_validated_arm
from flexarm.control.link_accuracy.variants import MODELS, REFERENCE, LinkVariant, as_variant
from flexarm.mechanics import locked_joint_modes, static_equilibrium
from flexarm.modes import CHARACTER_KINDS, match_modes, mode_character

__all__ = [
    "COST_QUANTITIES",
    "ValidationRow",
    "arm_modes",
    "arm_rows",
    "buildable",
    "cost_rows",
    "single_link_rows",
    "subject",
]

#: Extra modes of each model searched for the partners of the reference's.
SPARE_MODES = 4
#: Strain-energy share of a reference mode from which its share rows are written [-].
SHARE_ROW = 0.05
#: The cost section's quantities and units.
COST_QUANTITIES = {"nv": "-", "forward dynamics": "s"}
_LINK_UNITS = {
    "frequency": "Hz",
    "tip_deflection": "m",
    "tip_twist": "rad",
    "sag": "m",
    "torsion_frequency": "Hz",
}
_TWIST_QUANTITIES = ("tip_twist", "torsion_frequency")


class ValidationRow(NamedTuple):
    """One line of the validation table.

    Attributes:
        section: ``"link"``, ``"arm"``, ``"cost"`` or ``"experiment"``.
        case: What is measured on (``"link3"``, ``"straight"``, ...).
        quantity: The quantity (``"f1"``, ``"tip_deflection"``, ``"nv"``, ...).
        model: Link model name, with the segment count for ``precise``.
        value: The model's value (SI, see ``unit``; NaN: the model has no such quantity).
        reference: The reference value (closed form or ``precise`` N = 20; a cost:
            the ``paper`` model's).
        error: ``value / reference - 1`` [-] (NaN for a cost, or without a value).
        unit: Unit of ``value``.
    """

    section: str
    case: str
    quantity: str
    model: str
    value: float
    reference: float
    error: float
    unit: str


def row(section, case, quantity, label, value, reference, unit, error=True) -> ValidationRow:
    """A :class:`ValidationRow`; ``error=False``: a cost, its error NaN."""
    err = value / reference - 1.0 if error and reference != 0.0 else math.nan
    return ValidationRow(
        section, case, quantity, label, float(value), float(reference), float(err), unit
    )


def subject(arm) -> ValidatedArm:
    """``arm`` as a :class:`ValidatedArm` (ADAM parameters: the ADAM arm)."""
    return adam_validated_arm(arm) if isinstance(arm, AdamParams) else arm


def buildable(arm, models=MODELS) -> list[LinkVariant]:
    """The variants of ``models`` that ``arm``'s links can take (rod data, diameter, ...)."""
    arm = subject(arm)
    return [v for v in map(as_variant, models) if not arm.unbuildable(v)]


def single_link_rows(arm=None, models=MODELS) -> list[ValidationRow]:
    """Section 1: single clamped links against the Euler–Bernoulli closed forms."""
    arm = adam_validated_arm() if arm is None else subject(arm)
    rows = []
    for spec in arm.stations:
        ref = clamped_link_reference(spec)
        for v in buildable(arm, models):
            got = clamped_link_response(clamped_link_model(spec, v.model, v.segments, v.torsion))
            for key, unit in _LINK_UNITS.items():
                value = getattr(got, key)
                if key in _TWIST_QUANTITIES and not v.twists:
                    value = math.nan  # no twist coordinate: no such quantity
                rows.append(row("link", spec.link, key, v.label, value, getattr(ref, key), unit))
    return rows


def _modes(fm, q, count: int):
    q = static_equilibrium(fm, q).q
    modes = locked_joint_modes(fm, q)
    return modes.frequencies[:count], mode_character(fm, modes.shapes[:, :count], q)


def arm_modes(variant, posture, arm=None, count: int = 4, fm=None):
    """The arm's first ``count`` locked-joint modes at ``posture``: frequencies [Hz] and character.

    Args:
        variant: A :class:`LinkVariant` (or ``(model, segments[, torsion])``).
        posture: A posture name of ``arm`` or its value (ADAM: joint angles [rad]);
            the deflections are at gravity equilibrium.
        arm: The arm (default: ADAM's; ADAM parameters for ADAM with those).
        count: Number of modes.
        fm: The arm's model in ``variant`` (default: built here).

    Returns:
        ``(frequencies, character)`` (:class:`flexarm.modes.ModeCharacter`).
    """
    arm = adam_validated_arm() if arm is None else subject(arm)
    fm = arm.model(variant) if fm is None else fm
    value = dict(arm.postures)[posture] if isinstance(posture, str) else posture
    return _modes(fm, arm.place(fm, value), count)


def arm_rows(arm=None, models=MODELS, count: int = 4, built=None) -> list[ValidationRow]:
    """Section 2: the arm's first locked-joint modes against ``precise`` N = 20, by character.

    At each of the arm's postures, at gravity equilibrium; each of the reference's
    first ``count`` modes is paired with a mode of the model (out of its first
    ``count + 4``) by :func:`flexarm.modes.match_modes`. Empty if the arm cannot
    be built in the reference variant.

    Args:
        arm: The arm (default: ADAM's; ADAM parameters for ADAM with those).
        models: The variants (those the arm cannot take are left out).
        count: Modes per posture.
        built: Models already built, by variant (filled in as they are built).
    """
    arm = adam_validated_arm() if arm is None else subject(arm)
    built = {} if built is None else built
    if arm.unbuildable(REFERENCE):
        return []

    def model(v):
        if v not in built:
            built[v] = arm.model(v)
        return built[v]

    rows = []
    for case, posture in arm.postures:
        f_ref, c_ref = arm_modes(REFERENCE, posture, arm, count, model(REFERENCE))
        for v in buildable(arm, models):
            if v == REFERENCE:
                f, c = f_ref, c_ref
                index, overlap = np.arange(len(f_ref)), np.ones(len(f_ref))
            else:
                f, c = arm_modes(v, posture, arm, count + SPARE_MODES, model(v))
                index, overlap = match_modes(c_ref, c, f_ref, f)
            for k, (i, ov) in enumerate(zip(index, overlap, strict=True)):
                name = f"f{k + 1}"
                rows.append(row("arm", case, name, v.label, f[i], f_ref[k], "Hz"))
                rows.append(row("arm", case, f"{name} overlap", v.label, ov, 1.0, "-"))
                rows += _share_rows(case, name, v.label, c_ref, k, c, i)
    return rows


def _share_rows(case, name, label, c_ref, k, c, i) -> list[ValidationRow]:
    """Rows ``f<k> <link> <kind>``: the partner's strain-energy shares where the reference has some."""
    rows = []
    for link in c_ref.links:
        for kind in CHARACTER_KINDS:
            ref = c_ref.share(k, link, kind)
            if ref >= SHARE_ROW:
                got = c.share(i, link, kind) if link in c.links else 0.0
                rows.append(row("arm", case, f"{name} {link} {kind}", label, got, ref, "-"))
    return rows


def forward_dynamics_time(fm, q, calls: int = 200, blocks: int = 5) -> float:
    """Time of one ABA evaluation of ``fm`` at ``q`` at rest [s]: the best of ``blocks`` means."""
    model, data = fm.model, fm.model.createData()
    v, tau = np.zeros(model.nv), np.zeros(model.nv)
    best = math.inf
    for _ in range(blocks):
        start = time.perf_counter()
        for _ in range(calls):
            pin.aba(model, data, q, v, tau)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def cost_rows(arm=None, models=MODELS, built=None) -> list[ValidationRow]:
    """Section 3: each model's size ``nv`` and forward-dynamics time [s] on the arm.

    The reference of both is the ``paper`` model's (NaN without it); the error NaN.
    """
    arm = adam_validated_arm() if arm is None else subject(arm)
    built = {} if built is None else built
    measured = {}
    posture = arm.postures[0][0]
    for v in buildable(arm, models):
        fm = built[v] = built.get(v) or arm.model(v)
        q = arm.configuration(fm, posture)
        measured[v.label] = (fm.model.nv, forward_dynamics_time(fm, q))
    base = measured.get("paper", (math.nan, math.nan))
    rows = []
    for label, values in measured.items():
        for (quantity, unit), value, ref in zip(COST_QUANTITIES.items(), values, base, strict=True):
            rows.append(row("cost", arm.label, quantity, label, value, ref, unit, error=False))
    return rows
