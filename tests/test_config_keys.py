"""A configuration's keys by dotted name (control/sweep/config_keys.py): found, set, refused.

Every value set is checked on what the configuration's own parser makes of the
changed data (:func:`~flexarm.control.config.loader.parse_config`): the parsed
configuration equals the file's with exactly that field replaced.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from flexarm.control.config.loader import parse_config
from flexarm.control.sweep import run_sweep
from flexarm.control.sweep.config_keys import (
    check_key,
    configuration_keys,
    with_values,
)
from flexarm.control.sweep.config_sweep import make_config_points
from flexarm.exceptions import InvalidInputError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):
    data = tomllib.loads((EXAMPLES / name).read_text())
    return data, configuration_keys(data, EXAMPLES)


def _parse(data):
    return parse_config(data, EXAMPLES)


@pytest.fixture(scope="module")
def panda():
    return _load("panda_pair.toml")


def _set(data, keys, name, value):
    return _parse(with_values(data, {check_key(name, keys): value}, keys, EXAMPLES))


def _with_link(config, arm: int, link: str, **fields):
    """``config`` with fields of one link of one arm replaced (the expected result)."""
    arms = list(config.arms)
    links = tuple(
        dataclasses.replace(s, **fields) if s.link == link else s for s in arms[arm].links
    )
    arms[arm] = dataclasses.replace(arms[arm], links=links)
    return dataclasses.replace(config, arms=tuple(arms))


def test_the_issues_keys_are_keys(panda):
    _, keys = panda
    for name in ("task.K_hp", "servo.K_sv", "object.mass", "task.K_zi", "arm.panda_link4.EI"):
        assert keys[name].numeric, name
    assert keys["arm[1].panda_link4.EI"].value == 1000.0
    assert len(keys["arm.panda_link4.EI"].targets) == 2  # both arms
    _, limits = _load("panda_limits.toml")
    assert limits["qp.position_gain"].numeric and limits["arm.velocity_scale"].numeric


def test_a_links_ei_in_every_arm_or_in_one(panda):
    data, keys = panda
    base = _parse(data)
    both = _set(data, keys, "arm.panda_link4.EI", 750.0)
    expected = _with_link(base, 0, "panda_link4", EI_y=750.0, EI_z=750.0)
    assert both == _with_link(expected, 1, "panda_link4", EI_y=750.0, EI_z=750.0)
    one = _set(data, keys, "arm[1].panda_link4.EI", 750.0)
    assert one == _with_link(base, 1, "panda_link4", EI_y=750.0, EI_z=750.0)
    assert data["arm"][0]["link"][1]["EI"] == 1000.0  # the file's data is left alone


def test_ei_and_its_planes_replace_each_other(panda):
    data, keys = panda
    base = _parse(data)
    got = _set(data, keys, "arm.panda_link2.EI_y", 600.0)
    expected = _with_link(base, 0, "panda_link2", EI_y=600.0)
    assert got == _with_link(expected, 1, "panda_link2", EI_y=600.0)
    ur5, ur5_keys = _load("ur5_pair.toml")
    merged = _set(ur5, ur5_keys, "arm[0].forearm_link.EI", 2500.0)
    assert _with_link(_parse(ur5), 0, "forearm_link", EI_y=2500.0, EI_z=2500.0) == merged


def test_task_servo_qp_and_object_keys(panda):
    data, keys = panda
    base = _parse(data)
    got = _set(data, keys, "task.K_hp", 0.3)
    assert got == dataclasses.replace(
        base, experiment=dataclasses.replace(base.experiment, K_hp=0.3)
    )
    assert _set(data, keys, "servo.K_sv", 0.05).servo["K_sv"] == (0.05,)
    assert _set(data, keys, "object_mass", 2.5).object.mass == 2.5  # today's name
    assert _set(data, keys, "K_zi", 1.0).experiment.K_zi == 1.0  # a field the file leaves out
    assert _set(data, keys, "task.internal_force[0]", 12.0).experiment.internal_force[0] == 12.0
    limits, limit_keys = _load("panda_limits.toml")
    assert _set(limits, limit_keys, "qp.position_gain", 0.05).qp_options["position_gain"] == 0.05


def test_stiffness_scale_multiplies_every_links_stiffness(panda):
    data, keys = panda
    base = _parse(data)
    got = _set(data, keys, "stiffness_scale", 2.0)
    for arm, ref in zip(got.arms, base.arms, strict=True):
        for s, r in zip(arm.links, ref.links, strict=True):
            assert (s.EI_y, s.EI_z) == (2 * r.EI_y, 2 * r.EI_z)


def test_links_of_a_spec_file_are_keys_and_written_inline(tmp_path):
    text = (EXAMPLES / "ur5_pair.toml").read_text().split("[object]")
    head, rest = text[0].split("[[arm]]")[0], "[object]" + text[1]
    arm = "\n".join(
        line
        for line in (EXAMPLES / "ur5_pair.toml").read_text().split("[[arm]]")[1].splitlines()
        if line and not line.startswith(("[[arm.link]]", "link", "length", "EI", "axes", "damp"))
    )
    arms = "".join(f"[[arm]]\n{arm}\nspec = 'flexarm:urdf/ur5_spec.toml'\n" for _ in range(2))
    data = tomllib.loads(head + arms + rest)
    keys = configuration_keys(data, tmp_path)
    assert keys["arm.upper_arm_link.EI"].value == 5000.0
    got = parse_config(
        with_values(data, {"arm[0].upper_arm_link.EI": 4000.0}, keys, tmp_path), tmp_path
    )
    base = parse_config(data, tmp_path)
    assert got == _with_link(base, 0, "upper_arm_link", EI_y=4000.0, EI_z=4000.0)


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("task.K_hpp", "closest: task.K_hp"),
        ("arm.panda_link4.E", "closest: arm.panda_link4.EI"),
        ("arm.panda_link9.EI", "closest: arm.panda_link4.EI"),
        ("grasp.friction_coefficient", "compliant grasp only"),
        ("qp.position_gain", "QP law only"),
    ],
)
def test_a_key_the_configuration_does_not_have_is_named_with_the_closest(panda, name, words):
    with pytest.raises(InvalidInputError, match="a key of the configuration") as err:
        check_key(name, panda[1])
    assert err.value.field == "grid" and err.value.value == name and words in str(err.value)


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("task.law", "text"),
        ("task.gravity_compensation", "a switch"),
        ("object.size", "its elements are object.size[0] ... object.size[2]"),
        ("servo", "a table"),
    ],
)
def test_a_grid_over_a_non_numeric_key_is_refused(panda, name, words):
    with pytest.raises(InvalidInputError, match="a numeric key") as err:
        check_key(name, panda[1])
    assert words in str(err.value)


def test_a_value_the_parser_refuses_is_named_as_in_the_file():
    with pytest.raises(InvalidInputError, match=r"arm\[0\].link\[1\].EI: got -5.0"):
        make_config_points(EXAMPLES / "panda_pair.toml", ["arm.panda_link4.EI=-5"])
    with pytest.raises(InvalidInputError, match=r"task\.duration"):
        make_config_points(EXAMPLES / "panda_pair.toml", ["task.duration=0"])


def test_a_dotted_key_on_the_adam_pair_says_how(tmp_path):
    with pytest.raises(InvalidInputError, match=r"flexarm:examples/adam_pair\.toml"):
        run_sweep(["task.K_hp=0.2"], tmp_path, workers=1)


def test_points_cache_one_pair_per_model_and_keep_integers(panda):
    grid, points = make_config_points(
        EXAMPLES / "panda_pair.toml", ["task.K_hp=0.2,0.4", "arm.panda_link4.EI=500,1000"]
    )
    assert grid.shape == (2, 2) and len(points) == 4
    assert len({p.pair_key for p in points}) == 2  # K_hp does not rebuild the pair
    assert len({p.identity() for p in points}) == 4
    assert {p.law for p in points} == {"integral"} and points[0].model_name == "paper"
    _, seg = make_config_points(EXAMPLES / "panda_pair.toml", ["arm.panda_link4.segments=4"])
    assert seg[0].data["arm"][0]["link"][1]["segments"] == 4  # an integer, as the spec wants
