"""Tubes (flexarm.rod_section): ``inner_diameter`` sets the rod's mass and its section inertia.

Issue 30, point 13: real links are tubes. Checked against the annulus's closed
forms: :math:`A = \\pi(d^2 - d_i^2)/4`, rotary inertia :math:`m(r^2 + r_i^2)/4`
about a transverse axis and :math:`m(r^2 + r_i^2)/2` about the rod's axis; the
link model's inertia is read back from Pinocchio's model, not from flexarm's
formulas.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import FlexibleModel, make_flexible
from flexarm.exceptions import InvalidSpecError
from flexarm.rod_section import inertia_radius, section_area
from flexarm.spec import DEFAULT_DENSITY, FlexibleLinkSpec, load_specs

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "urdf" / "adam_arm.urdf"
SPEC = REPO / "urdf" / "adam_arm_spec.toml"


def test_the_section_of_a_tube():
    d, d_i = 0.08, 0.07
    assert section_area(d, d_i) == pytest.approx(math.pi * (d**2 - d_i**2) / 4, rel=1e-15)
    assert inertia_radius(d, d_i) ** 2 == pytest.approx((d**2 + d_i**2) / 4, rel=1e-15)
    assert section_area(d) == math.pi * d**2 / 4 and inertia_radius(d) == d / 2  # solid, exact


def test_a_tube_is_lighter_and_its_mass_is_rho_a_l():
    solid = FlexibleLinkSpec("l", 0.4, 2e5, diameter=0.08, model="beam")
    tube = dataclasses.replace(solid, inner_diameter=0.07)
    assert tube.rod_mass == pytest.approx(
        DEFAULT_DENSITY * math.pi * (0.08**2 - 0.07**2) / 4 * 0.4, rel=1e-14
    )
    assert tube.rod_mass < solid.rod_mass
    # GJ = EI/(1 + nu) for a tube as for a solid rod (J = 2 I for both sections).
    assert tube.torsional_stiffness == solid.torsional_stiffness == 2e5 / 1.3


@pytest.mark.parametrize(
    ("inner", "says"),
    [(0.08, "a bore in [0, diameter"), (0.09, "a bore"), (-0.01, ">= 0")],
)
def test_a_bore_must_lie_inside_the_rod(inner, says):
    with pytest.raises(InvalidSpecError) as err:
        FlexibleLinkSpec("l", 0.4, 2e5, diameter=0.08, inner_diameter=inner)
    assert err.value.field == "inner_diameter" and says in str(err.value)


def test_a_bore_needs_a_diameter():
    with pytest.raises(InvalidSpecError, match="a diameter to go with it"):
        FlexibleLinkSpec("l", 0.4, 2e5, mass_per_length=1.0, inner_diameter=0.01)


def _total_inertia(fm) -> pin.Inertia:
    """Every body of the model, at the neutral posture, as one inertia in the world frame."""
    data = fm.model.createData()
    pin.forwardKinematics(fm.model, data, fm.neutral())
    total = pin.Inertia.Zero()
    for j in range(fm.model.njoints):
        total += data.oMi[j].act(fm.model.inertias[j])
    return total


@pytest.mark.parametrize("model", ["beam", "beam2", "beam2c", "precise"])
def test_the_tubes_section_inertia_reaches_the_model(model):
    """Tube minus solid rod of the same mass: m r_i^2/4 twice and m r_i^2/2 about the axis."""
    base = [dataclasses.replace(s, model=model, segments=4) for s in load_specs(SPEC)]
    link3 = base[0]
    rho_a = link3.rod_mass_per_length  # the solid rod's, kept: the same mass, the same COM
    d_i = 0.6 * link3.diameter
    tube = dataclasses.replace(link3, mass_per_length=rho_a, inner_diameter=d_i)
    solid = dataclasses.replace(link3, mass_per_length=rho_a)
    models = [
        FlexibleModel.from_urdf(make_flexible(ARM, [spec, *base[1:]])) for spec in (solid, tube)
    ]
    a, b = (_total_inertia(fm) for fm in models)
    assert b.mass == pytest.approx(a.mass, rel=1e-14)
    np.testing.assert_allclose(b.lever, a.lever, rtol=0, atol=1e-15)
    m_rod, r_i2 = rho_a * link3.length, (d_i / 2) ** 2
    diff = np.linalg.eigvalsh(b.inertia - a.inertia)
    scale = np.max(np.abs(a.inertia))
    np.testing.assert_allclose(
        diff, [m_rod * r_i2 / 4, m_rod * r_i2 / 4, m_rod * r_i2 / 2], rtol=0, atol=1e-12 * scale
    )
