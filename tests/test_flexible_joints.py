"""Flexible joints written into a URDF (flexarm.flexible_joints) and the model built from it.

The reference values are closed forms of the two-inertia model: one rigid link of
inertia :math:`J_{link} = I_{zz} + m d^2` about a vertical joint axis (from the URDF's
``<inertial>``, so gravity does not load it) on a spring :math:`k`, driven by a motor
of inertia :math:`J_m`: locked motor :math:`\\omega^2 = k/J_{link}`, free motor
:math:`\\omega^2 = k (1/J_m + 1/J_{link})`. Eigen-solvers of 2x2 symmetric problems
are exact to rounding, so 1e-6 relative (the issue's tolerance) has a wide margin.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from flexarm.cli.main import main
from flexarm.exceptions import InvalidInputError, InvalidSpecError
from flexarm.flexarm_element import read_flexible_joints
from flexarm.joint_spec import FlexibleJointSpec
from flexarm.mechanics import locked_joint_modes, motor_free_modes
from flexarm.model import FlexibleModel
from flexarm.modes import mode_character
from flexarm.spec import FlexibleLinkSpec
from flexarm.urdf_combine import combine_urdfs
from flexarm.urdf_swap import make_flexible

MASS, COM, IZZ = 1.5, 0.4, 0.02  # [kg], [m], [kg m^2]
J_LINK = IZZ + MASS * COM**2  # 0.26 kg m^2 about the joint axis
K = 800.0  # [N m/rad]
J_M = 0.05  # [kg m^2]

ONE_LINK = f"""<robot name="one">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.5" effort="40" velocity="3"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="{COM} 0 0"/><mass value="{MASS}"/>
      <inertia ixx="0.001" iyy="0.03" izz="{IZZ}" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="fixed_tool" type="fixed"><parent link="arm"/><child link="tool"/>
    <origin xyz="0.8 0 0"/></joint>
  <link name="tool"/>
  <joint name="slide" type="prismatic"><parent link="tool"/><child link="carriage"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.1" effort="10" velocity="1"/></joint>
  <link name="carriage"><inertial><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="wheel" type="continuous"><parent link="carriage"/><child link="disc"/>
    <axis xyz="0 0 1"/></joint>
  <link name="disc"><inertial><mass value="0.1"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


#: The same joint and link alone: the link side's inertia is J_LINK.
PENDULUM = ONE_LINK[: ONE_LINK.index('  <joint name="fixed_tool"')] + "</robot>"


def _frequencies(J_m):
    locked = math.sqrt(K / J_LINK) / (2 * math.pi)
    free = math.sqrt(K * (1.0 / J_m + 1.0 / J_LINK)) / (2 * math.pi)
    return locked, free


def _model(joints, urdf=ONE_LINK, **kwargs):
    return FlexibleModel.from_urdf(make_flexible(urdf, [], joints=joints), **kwargs)


# ------------------------------------------------------------ the written model
def test_the_joint_becomes_motor_side_rotor_and_spring():
    fm = _model([FlexibleJointSpec("j", K, 0.3, J_M)], locked={"slide": 0.0, "wheel": 0.0})
    model = fm.model
    motor, spring = model.getJointId("j"), model.getJointId("j_elastic")
    assert model.parents[spring] == motor
    # the motor side keeps its limits and URDF dynamics; the spring is passive
    iv = model.joints[motor].idx_v
    assert (model.lowerPositionLimit[iv], model.upperPositionLimit[iv]) == (-2.0, 2.5)
    assert fm.joint_dynamics.damping[list(fm.theta_idx_v).index(iv)] == pytest.approx(0.1)
    assert list(fm.theta_idx_v) == [iv] and fm.joint_e_mask.tolist() == [True]
    (s,) = fm.joint_springs
    assert (s.joint, s.link, s.axis, s.stiffness, s.damping) == ("j_elastic", "j", "joint", K, 0.3)
    # the rotor: a massless thin disk on the axis, axial J_m, transverse J_m / 2
    rotor = model.inertias[motor]
    assert rotor.mass == 0.0
    np.testing.assert_allclose(rotor.inertia, np.diag([J_M / 2, J_M / 2, J_M]), atol=1e-15)
    assert fm.joints == (FlexibleJointSpec("j", K, 0.3, J_M),)


def test_zero_twist_keeps_every_frame_where_the_rigid_arm_has_it():
    rigid = FlexibleModel.from_urdf(ONE_LINK).model
    fm = _model(
        [FlexibleJointSpec("j", K, rotor_inertia=J_M), FlexibleJointSpec("slide", 5e4)],
        kinematics_only=True,
    )
    rng = np.random.default_rng(3)
    q_r = pin.randomConfiguration(rigid)
    q = fm.neutral()
    for j in range(1, rigid.njoints):
        jm, fj = rigid.joints[j], fm.model.joints[fm.model.getJointId(rigid.names[j])]
        q[fj.idx_q : fj.idx_q + fj.nq] = q_r[jm.idx_q : jm.idx_q + jm.nq]
    d_r, d_f = rigid.createData(), fm.model.createData()
    pin.framesForwardKinematics(rigid, d_r, q_r)
    pin.framesForwardKinematics(fm.model, d_f, q)
    for name in ("arm", "tool", "carriage", "disc"):
        a, b = d_r.oMf[rigid.getFrameId(name)], d_f.oMf[fm.model.getFrameId(name)]
        np.testing.assert_allclose(b.homogeneous, a.homogeneous, atol=1e-14)
    # a twist e of the spring turns the link side about the joint axis by e
    e = rng.uniform(-0.2, 0.2)
    q[fm.joint_springs[0].idx_q] = e
    pin.framesForwardKinematics(fm.model, d_f, q)
    rel = d_r.oMf[rigid.getFrameId("arm")].actInv(d_f.oMf[fm.model.getFrameId("arm")])
    np.testing.assert_allclose(pin.log3(rel.rotation), [0.0, 0.0, e], atol=1e-14)


def test_a_prismatic_joint_carries_its_reflected_mass():
    fm = _model([FlexibleJointSpec("slide", 5e4, rotor_inertia=0.7)], locked={"wheel": 0.0})
    rotor = fm.model.inertias[fm.model.getJointId("slide")]
    assert rotor.mass == pytest.approx(0.7)
    np.testing.assert_allclose(rotor.inertia, 0.0, atol=0.0)


def test_link_and_joint_flexibility_combine_and_the_pair_prefixes_both():
    link = FlexibleLinkSpec("arm", 0.5, 200.0, mass=1.0)
    text = make_flexible(ONE_LINK, [link], joints=[FlexibleJointSpec("j", K, rotor_inertia=J_M)])
    fm = FlexibleModel.from_urdf(text, locked={"slide": 0.0, "wheel": 0.0})
    assert fm.n_e == 3 and fm.joint_e_mask.tolist() == [True, False, False]
    assert [s.link for s in fm.links] == ["arm"]
    pair = combine_urdfs([text, text], [pin.SE3.Identity(), pin.SE3.Identity()])
    rows = read_flexible_joints(pair)
    assert [(r.spec.joint, r.spring) for r in rows] == [
        ("arm1_j", "arm1_j_elastic"),
        ("arm2_j", "arm2_j_elastic"),
    ]
    locked = {f"arm{i}_{n}": 0.0 for i in (1, 2) for n in ("slide", "wheel")}
    both = FlexibleModel.from_urdf(pair, locked=locked)
    assert [s.link for s in both.joint_springs] == ["arm1_j", "arm2_j"]
    assert both.n_e == 6


# ------------------------------------------------------------ the two frequencies
@pytest.mark.parametrize("source", ["rotor", "armature"])
def test_locked_and_free_motor_frequencies_are_the_two_inertia_ones(source):
    """Motor locked: sqrt(k/J_link)/2pi; no servo: sqrt(k (1/J_m + 1/J_link))/2pi, to 1e-6."""
    if source == "rotor":
        fm = _model([FlexibleJointSpec("j", K, rotor_inertia=J_M)], PENDULUM)
    else:  # the motor side's inertia is the servo's armature G_r^2 J_m
        fm = _model([FlexibleJointSpec("j", K)], PENDULUM, armature={"j": J_M})
    q = fm.neutral()
    f_locked, f_free = _frequencies(J_M)
    locked = locked_joint_modes(fm, q)
    free = motor_free_modes(fm, q)
    np.testing.assert_allclose(locked.frequencies, [f_locked], rtol=1e-6)
    np.testing.assert_allclose(free.frequencies, [0.0, f_free], rtol=1e-6, atol=1e-9)
    # both modes are the joint's: all of their strain energy in its spring
    char = mode_character(fm, free.shapes, q)
    assert char.joints == ("j",) and char.share(1, "j", "joint") == pytest.approx(1.0, abs=1e-12)
    assert char.label(1) == "j joint 100 %"


def test_flexarm_modes_prints_one_arms_two_frequencies(tmp_path, capsys):
    urdf, spec, out = tmp_path / "one.urdf", tmp_path / "spec.toml", tmp_path / "modes.json"
    urdf.write_text(PENDULUM)
    spec.write_text(f'[[joint]]\njoint = "j"\nstiffness = {K}\nrotor_inertia = {J_M}\n')
    assert main(["modes", str(urdf), "--spec", str(spec), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    f_locked, f_free = _frequencies(J_M)
    np.testing.assert_allclose(
        [m["frequency_hz"] for m in data["locked"]["modes"]], [f_locked], rtol=1e-6
    )
    np.testing.assert_allclose(
        [m["frequency_hz"] for m in data["free"]["modes"]], [0.0, f_free], rtol=1e-6, atol=1e-9
    )
    assert data["free"]["modes"][1]["character"] == {"j": {"joint": pytest.approx(1.0)}}
    assert "motors free (no servo)" in text and f"{f_free:.4f}" in text  # f [Hz]: 4 decimals


# ------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "name, words",
    [
        ("nope", "a joint of 'one'"),
        ("fixed_tool", "an actuated joint"),
        ("wheel", "continuous"),
    ],
)
def test_a_joint_that_cannot_be_flexible_is_named(name, words):
    with pytest.raises(InvalidSpecError) as err:
        make_flexible(ONE_LINK, [], joints=[FlexibleJointSpec("j", K), FlexibleJointSpec(name, K)])
    assert err.value.field == "joint[1].joint" and err.value.value == name
    assert words in str(err.value)


def test_a_joint_named_twice_or_no_spec_at_all_is_refused():
    with pytest.raises(InvalidSpecError) as err:
        make_flexible(ONE_LINK, [], joints=[FlexibleJointSpec("j", K), FlexibleJointSpec("j", 1.0)])
    assert err.value.field == "joint[1].joint"
    with pytest.raises(InvalidSpecError) as err:
        make_flexible(ONE_LINK, [], joints=["j"])
    assert err.value.field == "joint[0]"
    with pytest.raises(InvalidSpecError, match="at least one flexible link"):
        make_flexible(ONE_LINK, [])


def test_a_motor_side_without_inertia_is_refused_with_the_way_out():
    text = make_flexible(ONE_LINK, [], joints=[FlexibleJointSpec("j", K)])
    with pytest.raises(InvalidInputError) as err:
        FlexibleModel.from_urdf(text, locked={"slide": 0.0, "wheel": 0.0})
    assert err.value.field == "joint[0].rotor_inertia"
    assert "rotor_inertia" in err.value.expected and "armature" in err.value.expected
    # a model for kinematics only (a probe before the servo is known) is built
    assert FlexibleModel.from_urdf(text, kinematics_only=True).n_e == 1


@pytest.mark.parametrize("name", ["j", "j_elastic"])
def test_a_locked_flexible_joint_is_refused(name):
    text = make_flexible(ONE_LINK, [], joints=[FlexibleJointSpec("j", K, rotor_inertia=J_M)])
    with pytest.raises(InvalidInputError) as err:
        FlexibleModel.from_urdf(text, locked={name: 0.0})
    assert err.value.field == "locked" and err.value.value == name


def test_a_link_side_without_inertia_is_refused():
    """Two flexible joints around a point mass: the middle link turns at no kinetic energy."""
    point = """<robot name="two"><link name="base"/>
      <joint name="a" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="l1"/>
      <joint name="f" type="fixed"><parent link="l1"/><child link="m"/><origin xyz="0.5 0 0"/></joint>
      <link name="m"><inertial><mass value="1"/>
        <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="b" type="revolute"><parent link="m"/><child link="l2"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="l2"><inertial><origin xyz="0.3 0 0"/><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
    </robot>"""
    link = FlexibleLinkSpec("l1", 0.5, 100.0, tip=(0.5, 0.0, 0.0), mass=None)
    text = make_flexible(
        point.replace('<link name="l1"/>', '<link name="l1"><inertial><origin xyz="0.5 0 0"/>'
                      '<mass value="1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
                      'iyz="0"/></inertial></link>'),
        [link],
        joints=[FlexibleJointSpec("a", 100.0), FlexibleJointSpec("b", 100.0)],
    )  # fmt: skip
    with pytest.raises(InvalidInputError) as err:
        FlexibleModel.from_urdf(text, armature={"a": 0.1, "b": 0.1})
    assert err.value.field.startswith("joint[") and "beam" in str(err.value)
