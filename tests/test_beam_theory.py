"""Closed forms of a clamped rod (flexarm.links.beam_theory) against textbook values."""

from __future__ import annotations

import math

import pytest

from flexarm import InvalidInputError
from flexarm.links.beam_theory import (
    cantilever_first_frequency,
    cantilever_first_torsion_frequency,
    gravity_sag,
    tip_deflection,
    tip_twist,
)

EI, RHO_A, L = 288.1, 1.04, 0.359  # ADAM link 3: steel rod of 13 mm (Table 1)


def test_bare_cantilever_root():
    """No tip mass: the classical root beta*l = 1.875104068711961 (Euler-Bernoulli)."""
    f = cantilever_first_frequency(EI, RHO_A, L, 0.0)
    expected = 1.875104068711961**2 * math.sqrt(EI / (RHO_A * L**4)) / (2 * math.pi)
    assert f == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("ratio", [1.0, 10.0, 100.0])
def test_heavy_tip_mass_tends_to_rayleigh(ratio):
    """A heavy tip mass: sqrt(3EI / ((m_t + 33/140 m_rod) l^3)) (Rayleigh, exact as m_t grows)."""
    m_rod = RHO_A * L
    m_t = ratio * m_rod
    f = cantilever_first_frequency(EI, RHO_A, L, m_t)
    rayleigh = math.sqrt(3 * EI / ((m_t + 33 / 140 * m_rod) * L**3)) / (2 * math.pi)
    assert f < rayleigh  # Rayleigh's quotient bounds the first frequency from above
    assert f == pytest.approx(rayleigh, rel=0.01 / ratio)


def test_massless_rod_is_a_spring_and_mass():
    f = cantilever_first_frequency(EI, 0.0, L, 0.7)
    assert f == pytest.approx(math.sqrt(3 * EI / (0.7 * L**3)) / (2 * math.pi), rel=1e-14)


def test_torsion_quarter_wave():
    """First torsion mode of a clamped-free rod: a quarter wave, c = sqrt(GJ / rho I_p)."""
    GJ, rip = 224.32, 1e-5
    assert cantilever_first_torsion_frequency(GJ, rip, L) == pytest.approx(
        math.sqrt(GJ / rip) / (4 * L)
    )


def test_statics():
    assert tip_deflection(10.0, EI, L) == pytest.approx(10 * L**3 / (3 * EI))
    assert tip_twist(1.0, 224.32, L) == pytest.approx(L / 224.32)
    # Superposition of the distributed load and the tip load.
    both = gravity_sag(EI, RHO_A, L, 0.3)
    assert both == pytest.approx(gravity_sag(EI, RHO_A, L, 0.0) + gravity_sag(EI, 0.0, L, 0.3))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"EI": -1.0}, "EI"),
        ({"mass_per_length": -1.0}, "mass_per_length"),
        ({"length": 0.0}, "length"),
        ({"tip_mass": float("nan")}, "tip_mass"),
        ({"mass_per_length": 0.0, "tip_mass": 0.0}, "tip_mass"),
    ],
)
def test_bad_input(kwargs, field):
    args = {"EI": EI, "mass_per_length": RHO_A, "length": L, "tip_mass": 0.1, **kwargs}
    with pytest.raises(InvalidInputError) as info:
        cantilever_first_frequency(**args)
    assert info.value.field == field
