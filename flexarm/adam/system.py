"""The ADAM pair: two flexible ADAM arms holding a box (reference paper, Fig. 1)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..cooperative import DIRECTIONS, CooperativeSystem, box_between_hands, combine_urdfs
from ..input_checks import check_integer
from ..model import FlexibleModel
from ..sizes import MAX_SEGMENTS, check_pair_size
from .arm import adam_arm_armature, adam_flexible_urdf
from .params import PARAMS, AdamParams

__all__ = ["adam_configuration", "adam_system"]


def adam_configuration(model: pin.Model, params: AdamParams = PARAMS) -> np.ndarray:
    """The posture of the parameter file with zero deflections: arm 2 mirrors arm 1.

    Args:
        model: A model of the pair (joint names prefixed ``arm1_`` / ``arm2_``).
        params: The ADAM parameters.
    """
    q = pin.neutral(model)
    th1 = np.asarray(params.value("posture_arm1"))
    for prefix, angles in (("arm1_", th1), ("arm2_", -th1)):
        for name, angle in zip(params.value("joint_names"), angles, strict=True):
            q[model.joints[model.getJointId(prefix + name)].idx_q] = angle
    return q


def adam_system(
    params: AdamParams = PARAMS,
    constrained: Sequence[str] = DIRECTIONS,
    model: str = "paper",
    segments: int = 10,
    torsion: bool = False,
) -> CooperativeSystem:
    """Two ADAM arms side by side holding the box of the parameter file.

    ``model`` and ``segments`` choose the link model of links 3 and 5
    (:mod:`flexarm.links`); the default is the paper's lumped model.
    ``torsion=True`` gives ``beam`` / ``beam2`` links a twist coordinate
    (:class:`~flexarm.spec.FlexibleLinkSpec`'s ``torsion``).

    The object frame :math:`\\Sigma_a` sits at the box centre, midway between the
    hands, with its x axis from hand 1 (the ``+y`` arm) towards hand 2 and z up,
    so :math:`{}^aF_{rx} > 0` squeezes the box; its y axis then points forward
    (world ``+x``), the direction of the paper's motion.

    The pair has no grasp model: the box held by friction is a plant of a run
    (``run_experiment(system, plant="compliant", contact=...)``, :mod:`flexarm.contact`).
    """
    check_pair_size("segments", model, check_integer("segments", segments, 1, MAX_SEGMENTS))
    urdf = adam_flexible_urdf(params, model, segments, torsion)
    bases = [pin.SE3(np.eye(3), np.asarray(p, float)) for p in params.value("base_positions")]
    armature = {**adam_arm_armature(params, "arm1_"), **adam_arm_armature(params, "arm2_")}

    # Place the object from the hands' poses at the posture (zero deflection).
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], bases)).model
    q = adam_configuration(probe, params)
    obj = box_between_hands(
        probe,
        q,
        ("arm1_grasp", "arm2_grasp"),
        params.value("object_mass"),
        params.value("object_size"),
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
