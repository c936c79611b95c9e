"""FlexibleLinkSpec: validation, stiffness 3EI/l^3 (Table 1), TOML spec files."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexarm import (
    FlexarmError,
    FlexibleLinkSpec,
    InvalidInputError,
    InvalidSpecError,
    load_specs,
    specs_from_dicts,
)

# Table 1 of the reference paper (independent of flexarm/adam/params.py).
TABLE1 = {
    "link3": {"elastic_length": 0.359, "EI": 288.1, "GJ": 224.32, "mass": 0.7},
    "link5": {"elastic_length": 0.394, "EI": 100.8, "GJ": 78.54, "mass": 0.5},
}


def _spec(**overrides) -> FlexibleLinkSpec:
    kwargs = {"link": "link3", "length": 0.359, "EI_y": 288.1, "GJ": 224.32, "mass": 0.7}
    kwargs.update(overrides)
    return FlexibleLinkSpec(**kwargs)


def _assert_names(exc: InvalidSpecError, field: str, value_text: str) -> None:
    message = str(exc)
    assert field in message, message
    assert value_text in message, message
    assert exc.field.endswith(field)


# ----------------------------------------------------------------- stiffness
def test_table1_link3_stiffness():
    t = TABLE1["link3"]
    spec = FlexibleLinkSpec(
        link="link3", length=t["elastic_length"], EI_y=t["EI"], GJ=t["GJ"], mass=t["mass"]
    )
    np.testing.assert_allclose(spec.stiffness, (18_680.0, 18_680.0), rtol=1e-3)
    np.testing.assert_allclose(spec.stiffness, [3 * 288.1 / 0.359**3] * 2, rtol=1e-12)


def test_table1_link5_stiffness():
    t = TABLE1["link5"]
    spec = FlexibleLinkSpec(
        link="link5", length=t["elastic_length"], EI_y=t["EI"], GJ=t["GJ"], mass=t["mass"]
    )
    np.testing.assert_allclose(spec.stiffness, (4_944.0, 4_944.0), rtol=1e-3)
    np.testing.assert_allclose(spec.stiffness, [3 * 100.8 / 0.394**3] * 2, rtol=1e-12)


def test_stiffness_per_axis_uses_its_own_EI():
    spec = FlexibleLinkSpec(link="a", length=0.5, EI_y=10.0, EI_z=40.0)
    np.testing.assert_allclose(spec.stiffness, (3 * 10.0 / 0.125, 3 * 40.0 / 0.125), rtol=1e-14)


def test_EI_z_defaults_to_EI_y():
    spec = FlexibleLinkSpec(link="a", length=0.5, EI_y=10.0)
    assert spec.EI_z == 10.0


def test_spec_is_frozen():
    spec = _spec()
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.length = 1.0  # type: ignore[misc]


def test_integer_inputs_become_floats():
    spec = FlexibleLinkSpec(link="a", length=1, EI_y=3)
    assert isinstance(spec.length, float)
    assert isinstance(spec.EI_y, float)
    np.testing.assert_allclose(spec.stiffness, (9.0, 9.0))


# ---------------------------------------------------------------- validation
BAD_NUMBERS = [0.0, -1.0, math.nan, math.inf, -math.inf, "abc", True]
BAD_CASES = [(f, v) for f in ("length", "EI_y", "EI_z", "GJ", "mass") for v in BAD_NUMBERS]
# None is the default of the optional fields, but not a value for the required ones.
BAD_CASES += [("length", None), ("EI_y", None)]


@pytest.mark.parametrize(("field", "value"), BAD_CASES, ids=repr)
def test_bad_positive_field_raises_naming_field_and_value(field, value):
    with pytest.raises(InvalidSpecError) as info:
        _spec(**{field: value})
    _assert_names(info.value, field, repr(value))
    assert info.value.value is value or (
        isinstance(value, float) and math.isnan(value) and math.isnan(info.value.value)
    )


def test_spec_error_is_a_flexarm_error_and_value_error():
    with pytest.raises(InvalidSpecError) as info:
        _spec(length=-0.1)
    assert isinstance(info.value, InvalidInputError)
    assert isinstance(info.value, FlexarmError)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("value", [-0.01, math.nan, math.inf])
def test_bad_damping_ratio(value):
    with pytest.raises(InvalidSpecError) as info:
        _spec(damping_ratio=value)
    _assert_names(info.value, "damping_ratio", repr(value))


def test_zero_damping_ratio_is_allowed():
    assert _spec(damping_ratio=0).damping_ratio == 0.0


@pytest.mark.parametrize("link", ["", None, 3])
def test_bad_link_name(link):
    with pytest.raises(InvalidSpecError) as info:
        _spec(link=link)
    _assert_names(info.value, "link", repr(link))


@pytest.mark.parametrize(
    "axes",
    [("y", "y"), ("y",), ("y", "z", "x"), ("y", "w"), ("Y", "Z"), "yy", ()],
    ids=repr,
)
def test_bad_axes(axes):
    with pytest.raises(InvalidSpecError) as info:
        _spec(axes=axes)
    _assert_names(info.value, "axes", repr(axes))


@pytest.mark.parametrize("axes", [("z", "y"), ("x", "y"), ["x", "z"], "x z"])
def test_good_axes_are_normalised_to_a_tuple(axes):
    spec = _spec(axes=axes)
    assert isinstance(spec.axes, tuple)
    assert spec.axes == tuple(axes.split() if isinstance(axes, str) else axes)


@pytest.mark.parametrize("tip", [(0.1, 0.2), (0.0, math.nan, 0.0), ("a", 0, 0), 5.0])
def test_bad_tip(tip):
    with pytest.raises(InvalidSpecError) as info:
        _spec(tip=tip)
    assert "tip" in str(info.value)


# ---------------------------------------------------------------- TOML files
def _write(tmp_path, text: str):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


GOOD_TOML = """
[[link]]
link = "link3"
length = 0.359
EI = 288.1
GJ = 224.32
mass = 0.7
damping_ratio = 0.02

[[link]]
link = "link5"
length = 0.394
EI_y = 100.8
EI_z = 120.0
axes = ["z", "y"]
"""


def test_load_specs_reads_every_field(tmp_path):
    specs = load_specs(_write(tmp_path, GOOD_TOML))
    assert [s.link for s in specs] == ["link3", "link5"]
    s3, s5 = specs
    assert (s3.length, s3.EI_y, s3.EI_z, s3.GJ, s3.mass, s3.damping_ratio) == (
        0.359,
        288.1,
        288.1,
        224.32,
        0.7,
        0.02,
    )
    assert (s5.EI_y, s5.EI_z, s5.axes, s5.mass, s5.GJ) == (100.8, 120.0, ("z", "y"), None, None)
    np.testing.assert_allclose(s3.stiffness, [3 * 288.1 / 0.359**3] * 2, rtol=1e-12)
    np.testing.assert_allclose(
        s5.stiffness, [3 * 100.8 / 0.394**3, 3 * 120.0 / 0.394**3], rtol=1e-12
    )


def test_EI_shorthand_sets_both_directions():
    (spec,) = specs_from_dicts([{"link": "a", "length": 0.5, "EI": 7.0}])
    assert spec.EI_y == spec.EI_z == 7.0


def test_EI_together_with_EI_y_is_rejected():
    with pytest.raises(InvalidSpecError) as info:
        specs_from_dicts([{"link": "a", "length": 0.5, "EI": 7.0, "EI_y": 8.0}])
    _assert_names(info.value, "EI", "7.0")


@pytest.mark.parametrize(
    ("typo", "line"),
    [("lenght", "lenght = 0.359"), ("EI_x", "EI_x = 1.0"), ("mas", "mas = 0.7")],
)
def test_typo_in_field_name_names_the_field(tmp_path, typo, line):
    text = GOOD_TOML.replace("length = 0.359", line) if typo == "lenght" else GOOD_TOML
    if typo != "lenght":
        text = text.replace("GJ = 224.32", f"GJ = 224.32\n{line}")
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, text))
    message = str(info.value)
    assert typo in message, message
    assert line.split(" = ")[1] in message, message
    assert "link[0]" in message, message


def test_typo_in_top_level_table_name(tmp_path):
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, GOOD_TOML.replace("[[link]]", "[[links]]", 1)))
    assert "links" in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "field", "value"),
    [
        ("length = 0.394", "length = -0.394", "length", "-0.394"),
        ("length = 0.394", "length = nan", "length", "nan"),
        ("EI_y = 100.8", "EI_y = 0.0", "EI_y", "0.0"),
        ("EI_y = 100.8", "EI_y = inf", "EI_y", "inf"),
        ("mass = 0.7", "mass = -0.7", "mass", "-0.7"),
    ],
)
def test_bad_value_in_spec_file(tmp_path, old, new, field, value):
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, GOOD_TOML.replace(old, new)))
    _assert_names(info.value, field, value)


def test_missing_required_field(tmp_path):
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, GOOD_TOML.replace("length = 0.394\n", "")))
    assert "link[1].length" in str(info.value)


def test_duplicate_link_in_spec_file(tmp_path):
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, GOOD_TOML.replace('"link5"', '"link3"')))
    _assert_names(info.value, "link", "'link3'")


def test_spec_file_not_toml(tmp_path):
    path = _write(tmp_path, "[[link]\nlink = ")
    with pytest.raises(InvalidSpecError) as info:
        load_specs(path)
    assert str(path) in str(info.value)


def test_spec_file_missing(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(InvalidSpecError) as info:
        load_specs(path)
    assert str(path) in str(info.value)


def test_spec_file_without_links(tmp_path):
    with pytest.raises(InvalidSpecError) as info:
        load_specs(_write(tmp_path, "# nothing\n"))
    assert "link" in str(info.value)


def test_entry_that_is_not_a_table():
    with pytest.raises(InvalidSpecError) as info:
        specs_from_dicts([42])
    _assert_names(info.value, "spec[0]", "42")


# ------------------------------------------------------- rod data, link models
def test_rod_mass_from_diameter_and_steel_density():
    """Table 1's 13 mm rod of 0.359 m, steel: rho pi d^2 / 4 l."""
    spec = _spec(diameter=0.013, model="beam")
    assert spec.rod_mass == pytest.approx(7850.0 * math.pi * 0.013**2 / 4 * 0.359, rel=1e-14)
    assert _spec(mass_per_length=0.8).rod_mass == pytest.approx(0.8 * 0.359)
    assert _spec().rod_mass == 0.0  # no rod data: the paper's massless spring


def test_torsional_stiffness_default_for_a_round_section():
    """Without GJ: EI / (1 + nu), nu = 0.3 (J = 2I, G = E / 2(1 + nu))."""
    assert _spec(GJ=None).torsional_stiffness == pytest.approx(288.1 / 1.3)
    assert _spec().torsional_stiffness == 224.32


@pytest.mark.parametrize(
    ("overrides", "field", "shown"),
    [
        ({"segments": 0}, "segments", "0"),
        ({"segments": 2.5}, "segments", "2.5"),
        ({"segments": True}, "segments", "True"),
        ({"segments": "4"}, "segments", "'4'"),
        ({"density": 0.0, "diameter": 0.01}, "density", "0.0"),
        ({"diameter": -0.01}, "diameter", "-0.01"),
        ({"mass_per_length": 0.0}, "mass_per_length", "0.0"),
        ({"density": 7850.0}, "density", "7850.0"),
        ({"mass_per_length": 5.0}, "mass", "0.7"),
        ({"model": "timoshenko"}, "model", "'timoshenko'"),
        ({"model": "precise"}, "diameter", "None"),
        ({"model": "beam2"}, "mass_per_length", "None"),
        ({"model": "beam"}, "mass_per_length", "None"),
    ],
)
def test_bad_rod_and_model_fields(overrides, field, shown):
    with pytest.raises(InvalidSpecError) as info:
        _spec(**overrides)
    _assert_names(info.value, field, shown)


def test_a_beam_without_rod_data_says_why():
    """Not the massless rod with all of the mass at the tip (another model) in silence."""
    with pytest.raises(InvalidSpecError, match=r"rod data .* 'beam' model") as info:
        _spec(model="beam")
    assert "massless" in str(info.value)


def test_a_diameter_far_from_ei_warns():
    from flexarm.exceptions import FlexarmWarning

    with pytest.warns(FlexarmWarning, match="EI_y"):
        _spec(diameter=0.05, mass=None)  # steel EI 6.3e4 N m^2, 220 x Table 1's
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _spec(diameter=0.013)  # Table 1: steel EI within 1 % of 288.1


def test_spec_file_model_defaults_and_overrides(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(
        'model = "precise"\nsegments = 4\n'
        '[[link]]\nlink = "a"\nlength = 0.3\nEI = 10.0\ndiameter = 0.005\nmass = 0.5\n'
        '[[link]]\nlink = "b"\nlength = 0.3\nEI = 10.0\ndiameter = 0.005\nmass = 0.5\n'
        'model = "beam"\n'
    )
    a, b = load_specs(path)
    assert (a.model, a.segments, b.model) == ("precise", 4, "beam")
    a, b = load_specs(path, model="beam2", segments=7)
    assert (a.model, b.model, a.segments, b.segments) == ("beam2", "beam2", 7, 7)
    path.write_text('modle = "beam"\n[[link]]\nlink = "a"\nlength = 0.3\nEI = 10.0\n')
    with pytest.raises(InvalidSpecError) as info:
        load_specs(path)
    assert "modle" in str(info.value)
