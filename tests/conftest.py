"""Session-wide fixtures: the ADAM default pair and a pair of flexible UR5s.

Only the two cooperative systems live here (they are slow to build and several
test files use them); everything else is module-scoped in its own file.
"""

from __future__ import annotations

import shutil
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import FlexibleLinkSpec, make_flexible
from flexarm.adam.system import adam_system
from flexarm.cooperative import CooperativeSystem, box_between_hands, combine_urdfs
from flexarm.model import FlexibleModel

#: The six actuated joints of the UR5, in chain order.
UR5_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: A posture found by inverse kinematics of the rigid UR5 (tool0 at (0.4, 0, 0.35) m
#: of its base, tool z axis along the base's +x): singular values of the tool0
#: Jacobian 1.85 ... 0.196, condition number about 9.4.
UR5_POSTURE = (-0.3507, -1.7824, 1.9361, -0.1536, 1.2201, -1.5708)
#: Base 2 faces base 1: rotated by pi about z, 1 m along x.
UR5_BASES = (
    pin.SE3.Identity(),
    pin.SE3(pin.utils.rotate("z", np.pi), np.array([1.0, 0.0, 0.0])),
)
UR5_GRASP_FRAME = "tool0"


def ur5_urdf_path() -> Path:
    import cmeel

    share = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share"
    path = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    if not path.is_file():  # pragma: no cover
        pytest.skip("example-robot-data's UR5 is not installed under cmeel.prefix")
    return path


def ur5_flexible_urdf() -> str:
    """The UR5 with flexible upper arm and forearm (links along local z: bend in x, y)."""
    specs = [
        FlexibleLinkSpec("upper_arm_link", 0.4, 5000.0, axes=("x", "y")),
        FlexibleLinkSpec("forearm_link", 0.4, 2000.0, EI_z=3000.0, axes=("x", "y")),
    ]
    return make_flexible(ur5_urdf_path(), specs)


def build_ur5_pair() -> CooperativeSystem:
    """Two flexible UR5s facing each other, holding a 2 kg box between their tools.

    Arm 2 has the same joint angles as arm 1, so its hand is the image of hand 1
    under the base-to-base transform. The object frame sits midway between the
    hands (x from hand 1 to hand 2, z up); its grasp placements come from the
    hands' poses at ``q0`` (all deflections zero).
    """
    urdf = ur5_flexible_urdf()
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], UR5_BASES))
    model = probe.model
    q0 = probe.neutral()
    for prefix in ("arm1_", "arm2_"):
        for name, angle in zip(UR5_JOINTS, UR5_POSTURE, strict=True):
            q0[model.joints[model.getJointId(prefix + name)].idx_q] = angle
    names = ("arm1_" + UR5_GRASP_FRAME, "arm2_" + UR5_GRASP_FRAME)
    obj = box_between_hands(model, q0, names, 2.0, (0.2, 0.1, 0.1))
    armature = {p + n: 0.1 for p in ("arm1_", "arm2_") for n in UR5_JOINTS}
    return CooperativeSystem(
        [urdf, urdf],
        UR5_BASES,
        (UR5_GRASP_FRAME, UR5_GRASP_FRAME),
        obj,
        q0,
        armature=armature,
    )


@pytest.fixture(scope="session")
def adam() -> CooperativeSystem:
    """The ADAM default (two planar 3-joint arms, 6D weld of rank 4)."""
    return adam_system()


@pytest.fixture(scope="session")
def ur5_pair() -> CooperativeSystem:
    """Two flexible UR5s holding a box: a spatial pair whose 6D weld has full rank."""
    return build_ur5_pair()


@pytest.fixture(scope="session")
def flexarm_command() -> list[str]:
    """The installed ``flexarm`` console script, as an argv prefix."""
    scripts = Path(sysconfig.get_path("scripts"))
    for candidate in (scripts / "flexarm", Path(sys.executable).parent / "flexarm"):
        if candidate.is_file():
            return [str(candidate)]
    found = shutil.which("flexarm")
    if found is None:  # pragma: no cover
        pytest.fail("the flexarm console script is not installed")
    return [found]


# ------------------------------------------------ the pendulum pair (joint dynamics)
PENDULUM_BASES = (pin.SE3.Identity(), pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])))


def _pendulum_urdf(damping=0.0, friction=0.0) -> str:
    """A 1 kg bar, 1 m pivot-to-hand, swinging about x; ``<dynamics>`` on its joint."""
    return f"""<robot name="pendulum">
  <link name="base"/>
  <link name="bar">
    <inertial><origin xyz="0 0 -0.5"/><mass value="1.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="hand"/>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="bar"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
    <dynamics damping="{damping!r}" friction="{friction!r}"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="bar"/><child link="hand"/><origin xyz="0 0 -0.5"/>
  </joint>
</robot>"""


def _pendulum_pair(damping=0.0, friction=0.0, angle=0.0, **kwargs) -> CooperativeSystem:
    """Two pendulums on one axis whose tips hold a light box: one welded swing."""
    urdf = _pendulum_urdf(damping, friction)
    model = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], PENDULUM_BASES)).model
    q0 = np.full(2, angle)
    obj = box_between_hands(model, q0, ("arm1_hand", "arm2_hand"), 0.5, (0.3, 0.05, 0.05))
    return CooperativeSystem([urdf, urdf], PENDULUM_BASES, ("hand", "hand"), obj, q0, **kwargs)


@pytest.fixture(scope="session")
def pendulum_urdf():
    """``pendulum_urdf(damping [N m s/rad], friction [N m]) -> str``."""
    return _pendulum_urdf


@pytest.fixture(scope="session")
def pendulum_pair():
    """``pendulum_pair(damping, friction, angle [rad], **CooperativeSystem kwargs)``."""
    return _pendulum_pair
