"""The pair's arms with the object as a free-flyer body of its own (no half-object bodies).

Both the independent reference (:mod:`flexarm.reference`, the object welded to
the hands by ``pin.RigidConstraintModel``) and the compliant grasp
(:mod:`flexarm.contact`, the object held by contact patches) start from this
tree: the arms rebuilt from the system's URDF, its armature, and a free-flyer
joint at the world origin carrying the object's spatial inertia. The arm
coordinates come first in ``q`` and ``v``, in the system's order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import pinocchio as pin

from .frames import frame_id
from .joint_dynamics import DEFAULT_FRICTION_BAND
from .model import FlexibleModel

if TYPE_CHECKING:
    from .cooperative import CooperativeSystem

__all__ = ["FreeFlyerModel", "free_flyer_model"]


class FreeFlyerModel(NamedTuple):
    """The arms plus a free-flying object.

    Attributes:
        arms: The arms alone (springs, theta/e index sets of the arm part of ``v``).
        model: Arms and object in one Pinocchio model (a model of its own).
        object_joint: Index of the object's free-flyer joint.
        hand_frames: The two hand frames in ``model``, by the system's frame names.
    """

    arms: FlexibleModel
    model: pin.Model
    object_joint: int
    hand_frames: tuple[int, int]


def free_flyer_model(system: CooperativeSystem) -> FreeFlyerModel:
    """Rebuild ``system``'s arms and attach its object as a free-flyer body.

    The hand frames are looked up by name with :func:`flexarm.frames.frame_id`
    (a link/joint name clash resolves to the body frame, as when the system
    was built). The arms keep the system's locked joints and its URDF joint
    friction (or none, as the system was built).
    """
    jd = system.fmodel.joint_dynamics  # the system's joint friction and locked joints, as built
    arms = FlexibleModel.from_urdf(
        system.urdf,
        gravity=system.model.gravity.linear,
        joint_dynamics=jd is not None,
        friction_band=DEFAULT_FRICTION_BAND if jd is None else jd.velocity_band,
        locked=system.locked,
    )
    model = pin.Model(arms.model)  # a copy: the free-flyer is added to it
    model.armature[: model.nv] = system.model.armature
    obj = system.object
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
    model.appendBodyToJoint(joint, obj.spatial_inertia, pin.SE3.Identity())
    hands = tuple(frame_id(model, system.model.frames[a.hand_frame].name) for a in system.arms)
    return FreeFlyerModel(arms, model, joint, hands)
