"""A URDF's tree and physical plausibility, checked before a parser sees it (flexarm.urdf_check).

Issue 30's URDF cases: urdfdom printed its own lines ("Two root links found",
"Material [m] has malformed color rgba values", ...) before flexarm's error; a
joint whose parent is its child, a kinematic loop, a 1e30 kg link, limits in
the wrong order and a negative velocity limit were accepted (the loop reached
Pinocchio as "Model does not have any body named ..."). Every case is one
:class:`~flexarm.exceptions.URDFError` naming the element, with no output of
urdfdom's own (captured at the file-descriptor level, where C++ writes).
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexarm.exceptions import URDFError
from flexarm.model import FlexibleModel
from flexarm.urdf_check import MAX_LINK_INERTIA, MAX_LINK_MASS

INERTIA = '<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/>'


def _link(name: str, mass: float = 1.0, inertia: float = 0.01) -> str:
    return (
        f'<link name="{name}"><inertial><mass value="{mass!r}"/>'
        f"{INERTIA.format(i=repr(inertia))}</inertial></link>"
    )


def _joint(name, parent, child, kind="revolute", limit=(-1.0, 1.0, 10.0, 2.0), extra="") -> str:
    lo, hi, effort, velocity = limit
    lim = f'<limit lower="{lo!r}" upper="{hi!r}" effort="{effort!r}" velocity="{velocity!r}"/>'
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/>{lim if kind != "fixed" else ""}{extra}</joint>'
    )


def _robot(*parts: str) -> str:
    return '<robot name="r">' + "".join(parts) + "</robot>"


def _chain(**kw) -> str:
    return _robot(_link("a"), _link("b", **kw), _joint("j", "a", "b"))


def refused(capfd, urdf: str, *needles: str) -> str:
    with pytest.raises(URDFError) as err:
        FlexibleModel.from_urdf(urdf)
    message = str(err.value)
    for needle in needles:
        assert needle in message, (needle, message)
    out, err_text = capfd.readouterr()
    assert out == "" and err_text == "", (out, err_text)  # nothing of urdfdom's own
    return message


CASES = {
    "two roots": (
        _robot(_link("a"), _link("b"), _link("c"), _joint("j", "a", "b")),
        ["2 root links", "'a'", "'c'"],
    ),
    "parent is child": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b"), _joint("k", "b", "b")),
        ["joint 'k'", "parent and child"],
    ),
    "kinematic loop": (
        _robot(
            _link("a"),
            _link("b"),
            _link("c"),
            _joint("j", "a", "b", "fixed"),
            _joint("k", "b", "c", "fixed"),
            _joint("l", "c", "b", "fixed"),
        ),
        ["link 'b'", "kinematic loop"],
    ),
    "loop without a root": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b"), _joint("k", "b", "a")),
        ["no root link"],
    ),
    "1e30 kg link": (_chain(mass=1e30), ["link 'b' <mass value>", "at most 100000 kg"]),
    "huge inertia": (_chain(inertia=1e9), ["link 'b' <inertia>", "principal moment"]),
    "limits swapped": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b", limit=(1.0, -1.0, 10.0, 2.0))),
        ["joint 'j'", "lower <= upper"],
    ),
    "negative velocity limit": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b", limit=(-1.0, 1.0, 10.0, -2.0))),
        ["joint 'j' <limit velocity='-2.0'>", ">= 0"],
    ),
    "negative effort limit": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b", limit=(-1.0, 1.0, -10.0, 2.0))),
        ["<limit effort='-10.0'>"],
    ),
    "friction above the effort limit": (
        _robot(
            _link("a"),
            _link("b"),
            _joint("j", "a", "b", extra='<dynamics damping="0.1" friction="20.0"/>'),
        ),
        ["<dynamics friction='20.0'>", "effort"],
    ),
    "garbage rgba": (
        _robot(
            _link("a"),
            _link("b"),
            _joint("j", "a", "b"),
            '<material name="m"><color rgba="abc"/></material>',
        ),
        ["<color rgba>", "'abc'"],
    ),
    "garbage mimic": (
        _robot(
            _link("a"), _link("b"), _joint("j", "a", "b", extra='<mimic joint="j" multiplier="x"/>')
        ),
        ["<mimic multiplier>"],
    ),
    "garbage safety controller": (
        _robot(
            _link("a"),
            _link("b"),
            _joint("j", "a", "b", extra='<safety_controller soft_lower_limit="x" k_velocity="1"/>'),
        ),
        ["<safety_controller soft_lower_limit>"],
    ),
    "garbage calibration": (
        _robot(_link("a"), _link("b"), _joint("j", "a", "b", extra='<calibration rising="x"/>')),
        ["<calibration rising>"],
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_urdf_is_one_error_and_urdfdom_prints_nothing(capfd, case):
    urdf, needles = CASES[case]
    refused(capfd, urdf, *needles)


def test_a_kinematic_loop_in_a_pair_configuration_names_the_urdf(tmp_path):
    """The loop is refused where the arm is read, not as a missing hand frame later."""
    from pathlib import Path

    from flexarm.control.config.pair import build_pair

    repo = Path(__file__).resolve().parents[1]
    arm = (repo / "urdf" / "adam_arm.urdf").read_text()
    loop = '<joint name="loop" type="fixed"><parent link="link5"/><child link="link3"/></joint>'
    (tmp_path / "loop.urdf").write_text(arm.replace("</robot>", loop + "</robot>"))
    text = (repo / "examples" / "adam_pair.toml").read_text()
    text = text.replace(
        "flexarm:urdf/adam_arm_spec.toml", str(repo / "urdf" / "adam_arm_spec.toml")
    )
    cfg = tmp_path / "pair.toml"
    cfg.write_text(text.replace('"flexarm:urdf/adam_arm.urdf"', f'"{tmp_path / "loop.urdf"}"', 1))
    with pytest.raises(URDFError) as err:
        build_pair(cfg)
    assert "loop.urdf" in str(err.value) and "link 'link3'" in str(err.value)
    assert "kinematic loop" in str(err.value)


@settings(max_examples=40)  # the rest: conftest's profile
@given(
    mass=st.floats(min_value=0.0, max_value=1e31, allow_nan=False),
    inertia=st.floats(min_value=0.0, max_value=1e10, allow_nan=False),
    limits=st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-5, 50), st.floats(-5, 10)),
)
def test_plausibility_over_generated_links_and_joints(capfd, mass, inertia, limits):
    """Built iff every value is within its bound (checked independently here); never urdfdom's lines."""
    lo, hi, effort, velocity = limits
    urdf = _robot(_link("a"), _link("b", mass, inertia), _joint("j", "a", "b", limit=limits))
    plausible = (
        mass <= MAX_LINK_MASS and inertia <= MAX_LINK_INERTIA and lo <= hi
        and effort >= 0 and velocity >= 0
    )  # fmt: skip
    try:
        FlexibleModel.from_urdf(urdf)
        built = True
    except URDFError:
        built = False
    assert built == plausible, (mass, inertia, limits)
    out, err = capfd.readouterr()
    assert out == "" and err == "", (out, err)
