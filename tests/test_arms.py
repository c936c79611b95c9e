"""One way to name the arms (control/config/arms.py): ADAM, a configuration, one arm.

The grasp posture of a configuration's arm is checked against the built pair by
forward kinematics: the arm alone, at that posture and placed at its base, puts
its hand where the pair's hand is (the same joint angles through two models).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm.cli import main
from flexarm.control.config import build_pair, load_config
from flexarm.control.config.arms import (
    NamedArms,
    override_links,
    pair_arms,
    parse_posture,
    resolve_arms,
)
from flexarm.exceptions import InvalidInputError, InvalidSpecError
from flexarm.one_arm import OneArm

REPO = Path(__file__).resolve().parents[1]
UR5_URDF = "example-robot-data:ur_description/urdf/ur5_robot.urdf"
UR5_SPEC = "flexarm:urdf/ur5_spec.toml"


@pytest.fixture(scope="module")
def ur5_named():
    return resolve_arms(str(REPO / "examples" / "ur5_pair.toml"))


@pytest.fixture(scope="module")
def ur5_built(ur5_named):
    return build_pair(ur5_named.config)


def test_nothing_names_adam():
    assert resolve_arms() == NamedArms("adam")
    assert resolve_arms().label == "ADAM pair"


def test_a_configuration_names_a_pair(ur5_named):
    assert ur5_named.kind == "pair" and ur5_named.config.name.startswith("Two flexible UR5s")
    assert ur5_named.source == REPO / "examples" / "ur5_pair.toml"
    prefixed = resolve_arms("flexarm:examples/ur5_pair.toml")
    assert prefixed.source.resolve() == ur5_named.source.resolve()


def test_a_urdf_and_its_spec_name_one_arm_with_both_prefixes():
    named = resolve_arms(UR5_URDF, UR5_SPEC, "shoulder_lift_joint=-1.57, elbow_joint=1.2")
    assert named.kind == "arm" and named.arm.urdf.name == "ur5_robot.urdf"
    assert [s.link for s in named.arm.links] == ["upper_arm_link", "forearm_link"]
    assert named.arm.posture == (("shoulder_lift_joint", -1.57), ("elbow_joint", 1.2))
    assert named.arm.urdf.is_file()


def test_a_urdf_without_spec_names_spec():
    with pytest.raises(InvalidInputError, match="--spec") as err:
        resolve_arms(UR5_URDF)
    assert err.value.field == "--spec" and "ends in .toml" in str(err.value)


@pytest.mark.parametrize("option", ["spec", "posture"])
def test_spec_or_posture_without_a_urdf_are_refused(option):
    kwargs = {option: "x"}
    with pytest.raises(InvalidInputError, match=f"--{option}"):
        resolve_arms(None, **kwargs)
    with pytest.raises(InvalidInputError, match=f"--{option}"):
        resolve_arms("flexarm:examples/ur5_pair.toml", **kwargs)


def test_missing_files_are_named(tmp_path):
    with pytest.raises(InvalidInputError, match="CONFIG"):
        resolve_arms(str(tmp_path / "none.toml"))
    with pytest.raises(InvalidInputError, match="URDF"):
        resolve_arms(str(tmp_path / "none.urdf"), UR5_SPEC)
    with pytest.raises(InvalidInputError, match="--spec"):
        resolve_arms(UR5_URDF, str(tmp_path / "none.toml"))


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("elbow_joint", "--posture"),
        ("=1", "--posture"),
        ("elbow_joint=x", "--posture elbow_joint"),
        ("elbow_joint=nan", "--posture elbow_joint"),
        ("elbow_joint=1e300", "--posture elbow_joint"),
        ("elbow_joint=1,elbow_joint=2", "--posture"),
    ],
)
def test_bad_postures_are_named(text, field):
    with pytest.raises(InvalidInputError) as err:
        parse_posture(text)
    assert err.value.field == field


def test_unknown_posture_joint_is_named_when_placed():
    arm = resolve_arms(UR5_URDF, UR5_SPEC, "elbow=1.0").arm
    fm = arm.model()
    with pytest.raises(InvalidInputError, match=r"posture\.elbow"):
        arm.configuration(fm)


def _hand(model, q, frame: str) -> pin.SE3:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)]


def test_pair_arms_hold_the_object_at_the_grasp_posture(ur5_named, ur5_built):
    """Each arm alone at its grasp posture, at its base, has its hand where the pair's is."""
    arms = pair_arms(ur5_named, ur5_built)
    assert [a.label for a in arms] == ["arm 1 of ur5_pair.toml", "arm 2 of ur5_pair.toml"]
    system = ur5_built.system
    for i, (arm, cfg) in enumerate(zip(arms, ur5_named.config.arms, strict=True)):
        assert arm.posture_name == "grasp" and len(arm.posture) == 6
        fm = arm.model()
        alone = cfg.base * _hand(fm.model, arm.configuration(fm), cfg.hand)
        in_pair = _hand(system.model, ur5_built.grasp.q, f"arm{i + 1}_{cfg.hand}")
        # The same angles through two kinematic models: rounding of a few products.
        np.testing.assert_allclose(alone.homogeneous, in_pair.homogeneous, atol=1e-12)


def test_a_configuration_without_flexible_links_is_named(tmp_path):
    text = (REPO / "examples" / "ur5_pair.toml").read_text()
    rigid = "\n".join(
        line
        for line in text.splitlines()
        if not line.startswith(("[[arm.link]]", "link =", "length", "EI", "axes", "damping_ratio"))
    )
    path = tmp_path / "rigid.toml"
    path.write_text(rigid)
    named = resolve_arms(str(path))
    with pytest.raises(InvalidInputError, match="flexible links"):
        pair_arms(named)


def test_override_links_replaces_every_links_model(ur5_named):
    assert override_links(ur5_named.config) is ur5_named.config
    with pytest.raises(InvalidSpecError, match="rod data"):  # the pair's links have no rod
        override_links(ur5_named.config, "beam")
    over = override_links(ur5_named.config, segments=7)
    assert {s.segments for a in over.arms for s in a.links} == {7}


def test_one_arm_refuses_no_links():
    with pytest.raises(InvalidSpecError, match="link"):
        OneArm(REPO / "urdf" / "adam_arm.urdf", ())


def test_every_command_takes_the_arms_argument(capsys):
    for command in ("info", "modes", "validate"):
        assert main([command, UR5_URDF]) == 2
        assert "flexarm: error: --spec" in capsys.readouterr().err
    assert main(["sweep", UR5_URDF, "--grid", "K_hp=1", "--out", "x"]) == 2
    assert "a sweep runs a pair" in capsys.readouterr().err


def test_configuration_loaded_once_is_what_load_config_gives(ur5_named):
    direct = load_config(REPO / "examples" / "ur5_pair.toml")
    assert direct == ur5_named.config
