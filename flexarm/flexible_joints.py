"""A flexible joint written into a URDF: the motor side, the rotor, the spring joint.

For each :class:`~flexarm.joint_spec.FlexibleJointSpec`, :func:`insert_flexible_joint`
rewrites the robot (yourdfpy) the design card's way:

* the actuated joint keeps its name, type, axis, origin, limits and dynamics
  and becomes the **motor side** :math:`\\theta`; its child is now
* a new body ``<joint>_rotor`` at the joint's frame carrying the rotor
  inertia reflected to the joint side: for a revolute joint a thin disk on the
  axis, axial moment ``rotor_inertia``, the two transverse moments half of it,
  and **no mass** (the motor's mass is already in the arm's URDF links; a mass
  here would count it twice; Pinocchio and :func:`flexarm.urdf_check.check_urdf_tree`
  accept a massless body with inertia); for a prismatic joint the reflected
  mass ``rotor_inertia`` [kg] as the body's mass at the joint origin (its weight
  acts, as a carriage's would). Without ``rotor_inertia`` the body is massless:
  the motor side's inertia is then the servo's armature ``model.armature``;
* a new passive joint ``<joint>_elastic`` of the same type and axis, at the
  rotor's origin, carrying the original child link: the **spring**
  :math:`e` (the link side is :math:`\\theta + e`). It has no position limit of
  its own; the URDF format needs one on a revolute or prismatic joint, so it
  gets bounds no spring of the model reaches (:data:`SPRING_BOUND_REVOLUTE`,
  :data:`SPRING_BOUND_PRISMATIC`), effort and velocity as the link springs'.

With zero twist every frame keeps its pose and the kinematics are the rigid
arm's. The spring data go into the ``<flexarm>`` element
(:mod:`flexarm.flexarm_element`): a ``<spring axis="joint">`` and a
``<flexible_joint>`` row.
"""

from __future__ import annotations

import copy

import numpy as np
import yourdfpy

from .exceptions import InvalidSpecError
from .flexarm_element import JOINT_AXIS, JointRecord, SpringRecord
from .joint_spec import FlexibleJointSpec

__all__ = [
    "SPRING_BOUND_PRISMATIC",
    "SPRING_BOUND_REVOLUTE",
    "elastic_joint_name",
    "insert_flexible_joint",
    "rotor_link_name",
]

#: Position bounds written on a revolute spring joint [rad] (no spring of a model twists that far).
SPRING_BOUND_REVOLUTE = np.pi
#: The same on a prismatic spring joint [m].
SPRING_BOUND_PRISMATIC = 1.0


def elastic_joint_name(joint: str) -> str:
    """Name of the passive spring joint of flexible joint ``joint``."""
    return f"{joint}_elastic"


def rotor_link_name(joint: str) -> str:
    """Name of the body that carries the rotor of flexible joint ``joint``."""
    return f"{joint}_rotor"


def _actuated_joint(robot, spec: FlexibleJointSpec, field: str):
    """The robot's joint ``spec.joint``, checked to be an actuated revolute or prismatic one."""
    joints = {j.name: j for j in robot.joints}
    if spec.joint not in joints:
        movable = sorted(n for n, j in joints.items() if j.type != "fixed")
        raise InvalidSpecError(
            f"{field}.joint", spec.joint, f"a joint of {robot.name!r} (one of {', '.join(movable)})"
        )
    joint = joints[spec.joint]
    if joint.type == "continuous":
        raise InvalidSpecError(
            f"{field}.joint",
            spec.joint,
            "a revolute or prismatic joint with position limits",
            "it is continuous: a flexible joint's motor side keeps the joint's limits and its "
            "spring one coordinate; make the joint revolute with limits in the URDF",
        )
    if joint.type not in ("revolute", "prismatic") or getattr(joint, "mimic", None) is not None:
        kind = "a mimic joint" if getattr(joint, "mimic", None) is not None else joint.type
        raise InvalidSpecError(
            f"{field}.joint",
            spec.joint,
            "an actuated joint (revolute or prismatic)",
            f"it is {kind}: no motor drives it",
        )
    return joint


def _rotor_inertial(spec: FlexibleJointSpec, joint_type: str, axis) -> yourdfpy.Inertial | None:
    """The rotor body's inertial: a thin disk on ``axis`` (revolute) or a mass (prismatic)."""
    if spec.rotor_inertia is None:
        return None
    J = spec.rotor_inertia
    if joint_type == "prismatic":
        return yourdfpy.Inertial(origin=np.eye(4), mass=J, inertia=np.zeros((3, 3)))
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    aa = np.outer(a, a)
    inertia = J * aa + 0.5 * J * (np.eye(3) - aa)  # thin disk: axial J, transverse J/2
    return yourdfpy.Inertial(origin=np.eye(4), mass=0.0, inertia=inertia)


def insert_flexible_joint(
    robot, spec: FlexibleJointSpec, existing: set, field: str = "joint"
) -> tuple[SpringRecord, JointRecord]:
    """Split joint ``spec.joint`` of ``robot`` into motor side, rotor and spring (module docstring).

    Args:
        robot: The yourdfpy robot, changed in place.
        spec: The flexible joint.
        existing: Link and joint names already used (updated with the new ones).
        field: Name of the spec in error messages (``joint[1]``).

    Returns:
        The spring's record and the ``<flexible_joint>`` row.

    Raises:
        InvalidSpecError: an unknown joint, one that is not actuated (fixed,
            floating, planar, mimic), a continuous joint, or a name clash.
    """
    joint = _actuated_joint(robot, spec, field)
    rotor, spring = rotor_link_name(spec.joint), elastic_joint_name(spec.joint)
    clash = sorted({rotor, spring} & existing)
    if clash:
        raise InvalidSpecError(f"{field}.joint", spec.joint, "no name clash", f"{clash[0]} exists")
    existing |= {rotor, spring}
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)
    bound = SPRING_BOUND_PRISMATIC if joint.type == "prismatic" else SPRING_BOUND_REVOLUTE
    elastic = yourdfpy.Joint(
        name=spring,
        type=joint.type,
        parent=rotor,
        child=joint.child,
        origin=np.eye(4),
        axis=axis.copy(),
        limit=yourdfpy.Limit(effort=1e6, velocity=1e3, lower=-bound, upper=bound),
    )
    inertial = _rotor_inertial(spec, joint.type, axis)
    robot.links.append(yourdfpy.Link(name=rotor, inertial=inertial))
    joint.child = rotor
    robot.joints.append(elastic)
    record = SpringRecord(spring, spec.joint, JOINT_AXIS, spec.stiffness, spec.damping, 0.0)
    return record, JointRecord(copy.copy(spec), spring)
