"""Frame lookup: a link/joint name clash resolves to the link's body frame, never a
Pinocchio ValueError; truly ambiguous or unknown names raise a flexarm error listing them."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexarm import FlexibleLinkSpec, FlexibleModel, InvalidInputError, make_flexible
from flexarm.cooperative import CooperativeSystem, box_between_hands, combine_urdfs
from flexarm.frames import frame_candidates, frame_id

_INERTIAL = (
    '<inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
    'ixy="0" ixz="0" iyz="0"/></inertial>'
)
#: A planar two-link arm whose second joint and its child link are both called "hand".
CLASH_URDF = f"""<robot name="clash">
<link name="base"/>
<link name="upper">{_INERTIAL.format(m=1.0)}</link>
<link name="hand">{_INERTIAL.format(m=0.5)}</link>
<joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
<joint name="hand" type="revolute"><parent link="upper"/><child link="hand"/>
  <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>"""


def test_pinocchio_itself_raises_on_the_clash():
    model = pin.buildModelFromXML(CLASH_URDF)
    with pytest.raises(ValueError):
        model.getFrameId("hand")


def test_clash_resolves_to_body_frame():
    model = pin.buildModelFromXML(CLASH_URDF)
    fid = frame_id(model, "hand")
    assert model.frames[fid].type == pin.FrameType.BODY
    types = {t for _, t in frame_candidates(model, "hand")}
    assert types == {pin.FrameType.BODY, pin.FrameType.JOINT}
    # Independent: the body frame of link "hand" is the one Pinocchio returns with the BODY filter.
    assert fid == model.getFrameId("hand", pin.FrameType.BODY)


def test_flexible_model_and_pair_with_clash():
    """The clash survives the URDF swap and a two-arm pair; the hand frame is the link."""
    urdf = make_flexible(CLASH_URDF, [FlexibleLinkSpec("upper", 0.5, 50.0, axes=("y", "z"))])
    fm = FlexibleModel.from_urdf(urdf)
    assert fm.model.frames[fm.frame_id("hand")].type == pin.FrameType.BODY
    bases = [pin.SE3(np.eye(3), np.array([0.0, 0.4, 0.0])), pin.SE3.Identity()]
    bases[1] = pin.SE3(pin.utils.rotate("z", np.pi), np.array([1.2, 0.4, 0.0]))
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], bases))
    q = probe.neutral()
    for p in ("arm1_", "arm2_"):
        q[probe.model.joints[probe.model.getJointId(p + "shoulder")].idx_q] = 0.3
        q[probe.model.joints[probe.model.getJointId(p + "hand")].idx_q] = -0.6
    obj = box_between_hands(probe.model, q, ("arm1_hand", "arm2_hand"), 0.5, (0.1, 0.1, 0.1))
    try:
        system = CooperativeSystem([urdf, urdf], bases, ("hand", "hand"), obj, q)
    except ValueError as exc:  # pragma: no cover - the point of the test
        assert type(exc) is not ValueError, f"raw ValueError leaked: {exc}"
        raise
    frame = system.model.frames[system.arms[0].hand_frame]
    assert frame.name == "arm1_hand" and frame.type == pin.FrameType.BODY


def test_unknown_and_ambiguous_names():
    model = pin.buildModelFromXML(CLASH_URDF)
    with pytest.raises(InvalidInputError, match="similar name"):
        frame_id(model, "han")
    # A joint frame and a sensor frame of one name, no body or operational frame: listed.
    model.addFrame(pin.Frame("shoulder", 1, 0, pin.SE3.Identity(), pin.FrameType.SENSOR))
    with pytest.raises(InvalidInputError) as err:
        frame_id(model, "shoulder", "hand_frames[0]")
    assert err.value.field == "hand_frames[0]"
    assert "JOINT" in str(err.value) and "SENSOR" in str(err.value)
    # One operational frame among others of that name is taken.
    op = model.addFrame(pin.Frame("shoulder", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert frame_id(model, "shoulder") == op
    with pytest.raises(InvalidInputError):
        frame_id(model, 3)
