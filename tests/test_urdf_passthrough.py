"""Nothing of the user's URDF is lost by make_flexible (flexarm.urdf_passthrough).

Expected contents come from the input XML itself (lxml), compared in canonical
form with whitespace removed; the round trip goes through yourdfpy (load and
write again) and lxml.
"""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from lxml import etree

from flexarm import FlexibleLinkSpec, FlexibleModel, make_flexible
from flexarm.cooperative import combine_urdfs
from flexarm.urdf_passthrough import carry_through, rename_references, unmodelled_elements

_INERTIAL = """<inertial><origin xyz="0 0 0.15"/><mass value="{m}"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>"""
_JOINT = """<joint name="{name}" type="revolute"><parent link="{p}"/><child link="{c}"/>
  <origin xyz="0 0 {z}"/><axis xyz="0 1 0"/>
  <limit lower="-2" upper="2" effort="50" velocity="3"/>{extra}</joint>"""

ROBOT_URDF = f"""<?xml version="1.0"?>
<robot name="arm" xmlns:vendor="http://example.com/vendor">
  <link name="base"/>
  <link name="link1">{_INERTIAL.format(m=2.0)}</link>
  <link name="link2">{_INERTIAL.format(m=1.5)}
    <visual><geometry><box size="0.05 0.05 0.3"/></geometry></visual></link>
  <link name="link3">{_INERTIAL.format(m=0.8)}</link>
  <link name="hand"/>
  {_JOINT.format(name="joint1", p="base", c="link1", z=0.1, extra="")}
  {_JOINT.format(name="joint2", p="link1", c="link2", z=0.3, extra="")}
  {
    _JOINT.format(
        name="joint3",
        p="link2",
        c="link3",
        z=0.3,
        extra='<dynamics damping="0.2" friction="0.1" K="7000" D="1"/>'
        '<safety_controller k_position="100" k_velocity="40" soft_lower_limit="-1.9" '
        'soft_upper_limit="1.9"/>',
    )
}
  <joint name="wrist" type="fixed"><parent link="link3"/><child link="hand"/>
    <origin xyz="0 0 0.3"/></joint>
  <transmission name="trans3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor3"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <transmission name="trans1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"><mechanicalReduction>100</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="link2"><material>Gazebo/Orange</material><mu1>0.2</mu1></gazebo>
  <gazebo reference="joint3"><provideFeedback>true</provideFeedback></gazebo>
  <gazebo>
    <plugin name="ft" filename="libgazebo_ros_ft_sensor.so"><jointName>joint3</jointName></plugin>
  </gazebo>
  <vendor:calibration date="2026-12-01"><offset joint="joint2" value="0.001"/></vendor:calibration>
</robot>
"""
SPECS = [FlexibleLinkSpec("link2", 0.25, 400.0, mass=1.0)]


def canonical(el) -> bytes:
    el = etree.fromstring(etree.tostring(el))
    for sub in el.iter():
        if sub.text is not None and not sub.text.strip():
            sub.text = None
        sub.tail = None
    return etree.tostring(el, method="c14n", exclusive=True)


def names(root, tag) -> set[str]:
    return {el.get("name") for el in root.findall(tag)}


@pytest.fixture(scope="module")
def source():
    return etree.fromstring(ROBOT_URDF.encode())


@pytest.fixture(scope="module", params=["paper", "beam2"])
def flexible(request):
    specs = SPECS
    if request.param != "paper":
        specs = [FlexibleLinkSpec("link2", 0.25, 400.0, mass=1.0, mass_per_length=1.0)]
    text = make_flexible(ROBOT_URDF, specs, model=request.param)
    return text, etree.fromstring(text.encode())


def test_unmodelled_elements_survive_unchanged(source, flexible):
    _, out = flexible
    expected = [canonical(el) for el in unmodelled_elements(source)]
    assert len(expected) == 6
    got = [canonical(el) for el in out if el.tag not in ("link", "joint", "flexarm")]
    assert got == expected


def test_references_still_name_links_and_joints_of_the_output(source, flexible):
    _, out = flexible
    links, joints = names(out, "link"), names(out, "joint")
    assert names(source, "link") <= links and names(source, "joint") <= joints
    for tr in out.findall("transmission"):
        assert all(j.get("name") in joints for j in tr.findall("joint"))
    for gz in out.findall("gazebo"):
        ref = gz.get("reference")
        assert ref is None or ref in links | joints
    # The re-parented child joint keeps its name (the transmission still drives it)
    # and now hangs from the flexible link's tip.
    assert out.find("joint[@name='joint3']/parent").get("link") == "link2_tip"


def test_joint_children_yourdfpy_drops_are_restored(source, flexible):
    _, out = flexible
    src = source.find("joint[@name='joint3']")
    dst = out.find("joint[@name='joint3']")
    assert canonical(dst.find("safety_controller")) == canonical(src.find("safety_controller"))
    assert dict(dst.find("dynamics").attrib) | {"damping": "0.2", "friction": "0.1"} == dict(
        dst.find("dynamics").attrib
    )
    assert {k: dst.find("dynamics").get(k) for k in ("K", "D")} == {"K": "7000", "D": "1"}


def test_round_trip_through_yourdfpy_and_lxml(flexible):
    text, out = flexible
    robot = yourdfpy.URDF.load(
        io.BytesIO(text.encode()),
        build_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    assert {j.name for j in robot.robot.joints} == names(out, "joint")
    assert {lk.name for lk in robot.robot.links} == names(out, "link")
    xml = robot.write_xml_string()
    rewritten = etree.fromstring(xml if isinstance(xml, bytes) else xml.encode())
    assert not rewritten.findall("transmission")  # yourdfpy alone loses them
    carry_through(out, rewritten)
    for tag in ("transmission", "gazebo", "{http://example.com/vendor}calibration"):
        assert [canonical(e) for e in rewritten.findall(tag)] == [
            canonical(e) for e in out.findall(tag)
        ]
    assert canonical(rewritten.find("joint[@name='joint3']/safety_controller")) == canonical(
        out.find("joint[@name='joint3']/safety_controller")
    )
    # And the flexible model still loads, joint friction included.
    fm = FlexibleModel.from_urdf(text)
    assert fm.n_e > 0 and fm.joint_dynamics is not None
    assert fm.joint_dynamics.joint_names[-1] == "joint3"


def test_combine_prefixes_the_carried_references():
    text = make_flexible(ROBOT_URDF, SPECS)
    bases = (pin.SE3.Identity(), pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.0])))
    combined = etree.fromstring(combine_urdfs([text, text], bases).encode())
    for prefix in ("arm1_", "arm2_"):
        refs = [gz.get("reference") for gz in combined.findall("gazebo") if gz.get("reference")]
        assert {f"{prefix}link2", f"{prefix}joint3"} <= set(refs)
        tr_joints = {j.get("name") for tr in combined.findall("transmission") for j in tr}
        assert {f"{prefix}joint1", f"{prefix}joint3"} <= tr_joints
    plugin_joints = [e.text for e in combined.iter("jointName")]
    assert sorted(plugin_joints) == ["arm1_joint3", "arm2_joint3"]
    # Names that are not links or joints are left alone.
    assert sorted(tr.get("name") for tr in combined.findall("transmission")) == [
        "trans1",
        "trans1",
        "trans3",
        "trans3",
    ]
    FlexibleModel.from_urdf(etree.tostring(combined).decode())  # Pinocchio still reads it


def test_rename_references_touches_only_renamed_names(source):
    renames = {"joint3": "elbow", "link2": "upper_arm"}
    for el in unmodelled_elements(source):
        new = rename_references(el, renames)
        before, after = canonical(el).decode(), canonical(new).decode()
        expected = before.replace('"joint3"', '"elbow"').replace('"link2"', '"upper_arm"')
        expected = expected.replace(">joint3<", ">elbow<")
        assert after == expected
    assert canonical(source.find("transmission")) != canonical(
        rename_references(source.find("transmission"), renames)
    )


def test_an_already_flexible_input_keeps_its_springs():
    once = make_flexible(ROBOT_URDF, SPECS)
    twice = make_flexible(once, [FlexibleLinkSpec("link1", 0.25, 600.0, mass=1.0)])
    fm = FlexibleModel.from_urdf(twice)
    assert sorted(s.link for s in fm.links) == ["link1", "link2"]
    assert fm.n_e == 4
    assert len(etree.fromstring(twice.encode()).findall("transmission")) == 2
