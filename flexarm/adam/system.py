"""The ADAM pair: two flexible ADAM arms holding a box (reference paper, Fig. 1)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..cooperative import DIRECTIONS, CooperativeSystem, RigidObject
from .arm import adam_arm_armature, adam_flexible_urdf
from .params import PARAMS, AdamParams

__all__ = ["adam_configuration", "adam_system"]


def adam_configuration(system: CooperativeSystem, params: AdamParams = PARAMS) -> np.ndarray:
    """The posture of the parameter file with zero deflections: arm 2 mirrors arm 1."""
    q = system.fmodel.neutral()
    th1 = np.asarray(params.value("posture_arm1"))
    q[system.arms[0].theta_idx_v] = th1
    q[system.arms[1].theta_idx_v] = -th1
    return q


def adam_system(
    params: AdamParams = PARAMS, constrained: Sequence[str] = DIRECTIONS
) -> CooperativeSystem:
    """Two ADAM arms side by side holding the box of the parameter file.

    The object frame :math:`\\Sigma_a` sits at the box centre, midway between the
    hands, with its x axis from hand 1 (the ``+y`` arm) towards hand 2 and z up,
    so :math:`{}^aF_{rx} > 0` squeezes the box; its y axis then points forward
    (world ``+x``), the direction of the paper's motion.
    """
    urdf = adam_flexible_urdf(params)
    bases = [pin.SE3(np.eye(3), np.asarray(p, float)) for p in params.value("base_positions")]
    armature = {**adam_arm_armature(params, "arm1_"), **adam_arm_armature(params, "arm2_")}

    # Place the object from the hands' poses at the posture (zero deflection).
    from ..cooperative import combine_urdfs
    from ..model import FlexibleModel

    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], bases))
    q = probe.neutral()
    th1 = np.asarray(params.value("posture_arm1"))
    v_idx = [
        probe.model.joints[probe.model.getJointId(f"arm{i}_{n}")].idx_q
        for i in (1, 2)
        for n in params.value("joint_names")
    ]
    q[v_idx[:3]] = th1
    q[v_idx[3:]] = -th1
    data = probe.model.createData()
    pin.framesForwardKinematics(probe.model, data, q)
    h1 = data.oMf[probe.model.getFrameId("arm1_grasp")]
    h2 = data.oMf[probe.model.getFrameId("arm2_grasp")]
    x_axis = h2.translation - h1.translation
    x_axis /= np.linalg.norm(x_axis)
    z_axis = np.array([0.0, 0.0, 1.0])
    R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    centre = 0.5 * (h1.translation + h2.translation)
    placement = pin.SE3(R, centre)
    obj = RigidObject.box(
        params.value("object_mass"),
        params.value("object_size"),
        placement,
        (placement.inverse() * h1, placement.inverse() * h2),
    )
    return CooperativeSystem(
        [urdf, urdf],
        bases,
        ("grasp", "grasp"),
        obj,
        q,
        armature=armature,
        gravity=params.value("gravity"),
        constrained=constrained,
    )
