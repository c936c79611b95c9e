"""The link models' accuracy table (flexarm.identify.accuracy) against a fresh computation.

Every link model's locked-joint modes of the ADAM arm at the table's three
postures are paired with ``precise`` (20 segments) by kind and order (the
k-th in-plane mode with the k-th in-plane mode) and their relative frequency
errors taken. The table must bound them (it is what a calibration trusts) and
must not overstate them by more than the rounding it documents (one
significant figure up, or 0.1 percentage point), so that it can fail both ways.
"""

from __future__ import annotations

import math

import pytest

from flexarm.adam.arm import adam_arm_specs, adam_rigid_urdf
from flexarm.identify import ArmModel
from flexarm.identify.accuracy import mode_accuracy

URDF = adam_rigid_urdf()
BENT = {"joint2": 0.3, "joint4": -1.2, "joint6": 0.8}
VARIANTS = [
    ("paper", 10, False), ("beam", 10, False), ("beam", 10, True), ("beam2", 10, False),
    ("beam2", 10, True), ("beam2c", 10, False), ("beam2c", 10, True), ("precise", 5, False),
    ("precise", 10, False),
]  # fmt: skip


def _by_kind(arm, joints):
    m = arm.modes([], joints, 16)
    out = {}
    for f, k in zip(m.frequencies, m.kinds, strict=True):
        out.setdefault(k, []).append(float(f))
    return out


@pytest.fixture(scope="module")
def reference():
    from flexarm.adam.params import PARAMS

    section6 = dict(zip(("joint2", "joint4", "joint6"), PARAMS.value("posture_arm1"), strict=True))
    posts = [{}, section6, BENT]
    arm = ArmModel(URDF, adam_arm_specs(model="precise", segments=20))
    return posts, [_by_kind(arm, p) for p in posts]


@pytest.mark.parametrize(
    "variant",
    VARIANTS,
    ids=lambda v: f"{v[0]}{v[1] if v[0] == 'precise' else ''}{'+t' if v[2] else ''}",
)
def test_the_table_bounds_each_models_errors(reference, variant):
    model, segments, torsion = variant
    posts, refs = reference
    arm = ArmModel(URDF, adam_arm_specs(model=model, segments=segments, torsion=torsion))
    worst = {}
    for joints, ref in zip(posts, refs, strict=True):
        got = _by_kind(arm, joints)
        for kind, freqs in ref.items():
            for order, f0 in enumerate(freqs[:4], start=1):
                have = got.get(kind, [])
                e = abs(have[order - 1] / f0 - 1) if order <= len(have) else math.inf
                worst[(kind, order)] = max(worst.get((kind, order), 0.0), e)
    for (kind, order), e in worst.items():
        bound = mode_accuracy(model, segments, torsion, kind, order)
        assert e <= bound, (kind, order, e, bound)
        if math.isfinite(bound) and math.isfinite(e) and model != "precise":
            assert bound <= max(1.5 * e, e + 1e-3), (kind, order, e, bound)
