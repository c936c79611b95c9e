"""Flexible-joint specifications: the dataclass, [[joint]] tables, spec files with both tables."""

from __future__ import annotations

import math

import pytest

from flexarm.exceptions import InvalidSpecError
from flexarm.joint_spec import FlexibleJointSpec, joint_specs_from_dicts, load_arm_spec
from flexarm.spec import load_specs

LINK = '[[link]]\nlink = "link3"\nlength = 0.359\nEI = 288.1\n'
JOINTS = (
    '[[joint]]\njoint = "joint2"\nstiffness = 2000.0\n\n'
    '[[joint]]\njoint = "joint4"\nstiffness = 1500.0\ndamping = 0.5\nrotor_inertia = 0.01\n'
)


def test_defaults_and_values_are_kept():
    s = FlexibleJointSpec("joint2", 2000)
    assert (s.joint, s.stiffness, s.damping, s.rotor_inertia) == ("joint2", 2000.0, 0.0, None)
    assert isinstance(s.stiffness, float)
    t = FlexibleJointSpec("joint4", 1.5e3, 0.5, 1e-2)
    assert (t.damping, t.rotor_inertia) == (0.5, 0.01)


@pytest.mark.parametrize(
    "field, value",
    [
        ("stiffness", -1.0),
        ("stiffness", math.nan),
        ("stiffness", 0.0),
        ("stiffness", math.inf),
        ("stiffness", "stiff"),
        ("damping", -0.1),
        ("damping", math.nan),
        ("rotor_inertia", 0.0),
        ("rotor_inertia", -1e-3),
    ],
)
def test_bad_values_name_the_field(field, value):
    kwargs = {"joint": "joint2", "stiffness": 100.0, field: value}
    with pytest.raises(InvalidSpecError) as err:
        FlexibleJointSpec(**kwargs)
    assert err.value.field == field
    # ... and in a table, its place in the file
    with pytest.raises(InvalidSpecError) as err:
        joint_specs_from_dicts([{"joint": "joint4", "stiffness": 10.0}, kwargs])
    assert err.value.field == f"joint[1].{field}"


@pytest.mark.parametrize(
    "tables, field",
    [
        ([{"joint": "joint2"}], "joint[0].stiffness"),
        ([{"stiffness": 1.0}], "joint[0].joint"),
        ([{"joint": "joint2", "stiffness": 1.0, "stifness": 2.0}], "joint[0].stifness"),
        ([{"joint": "", "stiffness": 1.0}], "joint[0].joint"),
        ([{"joint": "j", "stiffness": 1.0}, {"joint": "j", "stiffness": 2.0}], "joint[0].joint"),
        (["joint2"], "joint[0]"),
        ({"joint": "j"}, "joint"),
    ],
)
def test_bad_tables_name_the_field(tables, field):
    with pytest.raises(InvalidSpecError) as err:
        joint_specs_from_dicts(tables)
    assert err.value.field == field


def test_a_spec_file_holds_links_and_joints(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(LINK + "\n" + JOINTS)
    spec = load_arm_spec(path)
    assert [s.link for s in spec.links] == ["link3"]
    assert spec.joints == (
        FlexibleJointSpec("joint2", 2000.0),
        FlexibleJointSpec("joint4", 1500.0, 0.5, 0.01),
    )
    # load_specs keeps giving the links to a caller that wants them only
    assert [s.link for s in load_specs(path)] == ["link3"]
    # the links' overrides apply as in load_specs
    assert load_arm_spec(path, segments=3).links[0].segments == 3


def test_a_spec_file_of_joints_only(tmp_path):
    path = tmp_path / "joints.toml"
    path.write_text(JOINTS)
    spec = load_arm_spec(path)
    assert spec.links == () and len(spec.joints) == 2
    with pytest.raises(InvalidSpecError) as err:  # no links for a caller that wants links
        load_specs(path)
    assert err.value.field == "link"


@pytest.mark.parametrize(
    "text, field",
    [
        ("", "link"),
        ('joint = "joint2"\n', "joint"),
        (JOINTS + '[[joint]]\njoint = "joint6"\nstiffness = -3.0\n', "joint[2].stiffness"),
        ('[[joints]]\njoint = "joint2"\nstiffness = 1.0\n', "joints"),
    ],
)
def test_bad_spec_files_name_the_field(tmp_path, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InvalidSpecError) as err:
        load_arm_spec(path)
    assert err.value.field == field
