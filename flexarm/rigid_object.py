"""The rigid object the two hands hold (paper eq. 12) and a box between the hands.

:class:`RigidObject` carries the object's mass, inertia about its centre of mass
and the grasp placements of both hands in its frame; :func:`box_between_hands`
builds a uniform box whose x axis runs from hand 1 to hand 2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import InvalidInputError
from .frames import frame_id
from .input_checks import as_finite_matrix, check_positive

__all__ = ["RigidObject", "box_between_hands"]


@dataclass(frozen=True, eq=False)
class RigidObject:
    """The rigid object held by the two hands.

    Attributes:
        mass: Mass [kg].
        inertia: Rotational inertia about the centre of mass, in the object
            frame, ``(3, 3)`` [kg m^2].
        placement: Pose of the object frame :math:`\\Sigma_a` (origin at the
            centre of mass) in the world, ``transform_object_to_world``.
        grasp_placements: Pose of each hand's grasp frame in the object frame,
            ``(transform_grasp1_to_object, transform_grasp2_to_object)``.
        size: Box dimensions for drawing [m], optional.
    """

    mass: float
    inertia: np.ndarray
    placement: pin.SE3
    grasp_placements: tuple[pin.SE3, pin.SE3]
    size: tuple[float, float, float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "mass", check_positive("object.mass", self.mass))
        inertia = as_finite_matrix("object.inertia", self.inertia, (3, 3))
        if not np.allclose(inertia, inertia.T, atol=1e-12) or np.linalg.eigvalsh(inertia)[0] < 0:
            raise InvalidInputError(
                "object.inertia", inertia, "a symmetric positive semi-definite matrix [kg m^2]"
            )
        object.__setattr__(self, "inertia", inertia)
        if not isinstance(self.placement, pin.SE3):
            raise InvalidInputError("object.placement", self.placement, "a pinocchio.SE3")
        if len(self.grasp_placements) != 2 or not all(
            isinstance(g, pin.SE3) for g in self.grasp_placements
        ):
            raise InvalidInputError(
                "object.grasp_placements", self.grasp_placements, "two pinocchio.SE3"
            )

    @classmethod
    def box(cls, mass, size, placement, grasp_placements) -> RigidObject:
        """A homogeneous box of ``size`` = (a, b, c) [m] and ``mass`` [kg]."""
        a, b, c = (check_positive("object.size", s) for s in size)
        m = check_positive("object.mass", mass)
        inertia = m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        return cls(m, inertia, placement, tuple(grasp_placements), (a, b, c))

    @property
    def spatial_inertia(self) -> pin.Inertia:
        """The object's spatial inertia in its own frame."""
        return pin.Inertia(self.mass, np.zeros(3), self.inertia)


def box_between_hands(
    model: pin.Model, q, hand_frames: Sequence[str], mass: float, size
) -> RigidObject:
    """A box held by the two hands at ``q``, its frame midway between them.

    The object frame's x axis points from hand 1 to hand 2 (so
    :math:`{}^aF_{rx} > 0` squeezes the box), its z axis is the world z made
    orthogonal to x; the grasp placements are the hands' poses at ``q``.

    Args:
        model: A model holding both arms (e.g. ``FlexibleModel.from_urdf(combine_urdfs(...)).model``).
        q: Its configuration [rad, m].
        hand_frames: The two (prefixed) hand frame names.
        mass: Box mass [kg].
        size: Box dimensions [m].
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    h1, h2 = (data.oMf[frame_id(model, name, "hand_frames")] for name in hand_frames)
    x_axis = h2.translation - h1.translation
    _check_hands_hold(float(np.linalg.norm(x_axis)), size, hand_frames)
    x_axis /= np.linalg.norm(x_axis)
    z_axis = np.array([0.0, 0.0, 1.0]) - x_axis[2] * x_axis
    z_axis /= np.linalg.norm(z_axis)
    R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    placement = pin.SE3(R, 0.5 * (h1.translation + h2.translation))
    grasps = (placement.inverse() * h1, placement.inverse() * h2)
    return RigidObject.box(mass, size, placement, grasps)


#: Most a hand may be from the box it holds, beyond the box's own diagonal [m] (hand geometry).
HAND_REACH_MARGIN = 1.0


def _check_hands_hold(distance: float, size, hand_frames) -> None:
    """The two hands close enough to hold a box of ``size`` [m] between them (field ``hand_frames``).

    The hands are the box's grasp points, so they are at most its diagonal
    apart plus :data:`HAND_REACH_MARGIN` (a grasp frame inside the fingers);
    a base 1e9 m away made a box 1e9 m long, and closed-chain statics failed.
    """
    diagonal = float(np.linalg.norm(np.asarray(size, dtype=float)))
    if not distance <= diagonal + HAND_REACH_MARGIN:  # NaN too
        raise InvalidInputError(
            "hand_frames",
            tuple(hand_frames),
            f"hands that hold the box between them (at most its diagonal {diagonal:.3g} m "
            f"+ {HAND_REACH_MARGIN:g} m apart)",
            f"they are {distance:.4g} m apart: check the arms' base placements and joint guess",
        )
