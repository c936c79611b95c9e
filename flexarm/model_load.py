"""Loading a flexible URDF's Pinocchio model: flexarm's checks before and after Pinocchio.

:func:`pinocchio_model` (the tree and sizes checked before Pinocchio reads the
text), :func:`set_armature` (the servos' reflected rotor inertias),
:func:`check_locked` (no flexible joint locked) and :func:`check_motor_inertia`
(every flexible joint's motor side has an inertia), :func:`check_link_side_inertia`
(and its link side too); used by
:meth:`flexarm.model.FlexibleModel.from_urdf`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from .exceptions import InvalidInputError, URDFError
from .joint_dynamics import check_dynamics_elements
from .sizes import MAX_URDF_JOINTS, check_fits, data_bytes
from .urdf_check import check_urdf_tree
from .urdf_read import parse_urdf_xml

__all__ = [
    "check_link_side_inertia",
    "check_locked",
    "check_motor_inertia",
    "pinocchio_model",
    "set_armature",
]

#: Smallest eigenvalue of the mass matrix, relative to its largest, of a model accepted
#: with flexible joints [-] (a truly singular one is at rounding level, 1e-16).
MASS_MATRIX_RTOL = 1e-12


def pinocchio_model(text: str, label: str) -> pin.Model:
    """Pinocchio's model of a URDF text, after flexarm's own checks of the tree and sizes.

    Raises:
        URDFError: a malformed tree (:func:`flexarm.urdf_check.check_urdf_tree`),
            negative joint dynamics, more joints than Pinocchio's parser can
            recurse through, or a URDF Pinocchio refuses.
        InvalidInputError: a model whose data would not fit in memory.
    """
    check_urdf_tree(parse_urdf_xml(text, label), label)
    check_dynamics_elements(text)
    n_joints = text.count("<joint")
    if n_joints > MAX_URDF_JOINTS:
        raise URDFError(
            f"the URDF has {n_joints} joints, more than {MAX_URDF_JOINTS} (Pinocchio's "
            "parser recurses once per joint and crashes on much deeper chains)"
        )
    try:
        model = pin.buildModelFromXML(text)
    except Exception as exc:
        raise URDFError(f"Pinocchio cannot build a model from the URDF: {exc}") from exc
    check_fits(
        "urdf",
        f"a URDF of nv = {model.nv}",
        data_bytes(model.nv, model.njoints),
        f"one Pinocchio data object of this model (64 nv^3 bytes, nv = {model.nv})",
    )
    return model


def check_locked(locked: Mapping[str, float], joint_rows) -> None:
    """Refuse locking a flexible joint's motor side or spring (field ``locked``)."""
    for row in joint_rows:
        for name in (row.spec.joint, row.spring):
            if name in locked:
                raise InvalidInputError(
                    "locked",
                    name,
                    "joints that are no flexible joint's motor side or spring",
                    f"{row.spec.joint!r} is a flexible joint ([[joint]] table): remove its "
                    "[[joint]] table to lock it",
                )


def check_motor_inertia(fm) -> None:
    """Each flexible joint's motor side has an inertia: its rotor body's or an armature."""
    model = fm.model
    for i, spec in enumerate(fm.joints):
        if spec.rotor_inertia is not None:
            continue
        j = model.joints[model.getJointId(spec.joint)]
        if float(model.armature[j.idx_v]) > 0.0:
            continue
        raise InvalidInputError(
            f"joint[{i}].rotor_inertia",
            None,
            "a motor-side inertia: rotor_inertia in the [[joint]] table [kg m^2], or the "
            "servo's armature G_r^2 J_m on the joint ([servo] rotor_inertia, armature=)",
            f"joint {spec.joint!r} has neither: its motor side would be massless, its mass "
            "matrix singular",
        )


def set_armature(model: pin.Model, armature: Mapping[str, float]) -> None:
    """Write the reflected rotor inertias :math:`G_r^2 J_m` [kg m^2 or kg] to ``model.armature``."""
    for name, value in armature.items():
        if not model.existJointName(name):
            raise InvalidInputError("armature", name, "a joint name of the model")
        jid = model.getJointId(name)
        val = float(value)
        if not np.isfinite(val) or val < 0:
            raise InvalidInputError(f"armature[{name!r}]", value, "a finite value >= 0")
        j = model.joints[jid]
        model.armature[j.idx_v : j.idx_v + j.nv] = val


def check_link_side_inertia(fm) -> None:
    """Refuse flexible joints whose link side moves without inertia (a singular mass matrix).

    A flexible joint's link side must resist the spring's twist with an inertia.
    The ``paper`` link model lumps a link's mass at its tip as a point: a
    flexible joint carrying such a link, followed by another flexible joint, can
    turn it about the joint axis while the link's springs keep the point mass in
    place, at no kinetic energy. The mass matrix at the neutral configuration is
    checked (smallest eigenvalue against :data:`MASS_MATRIX_RTOL` of the largest).

    Raises:
        InvalidInputError: field ``joint[i]``, the flexible joint that moves most
            in the motion without inertia.
    """
    model = fm.model
    M = pin.crba(model, model.createData(), fm.neutral())
    M = np.triu(M) + np.triu(M, 1).T
    w, V = np.linalg.eigh(M)
    if w[0] > MASS_MATRIX_RTOL * w[-1]:
        return
    springs = fm.joint_springs
    i = int(np.argmax([abs(V[s.idx_v, 0]) for s in springs]))
    raise InvalidInputError(
        f"joint[{i}]",
        fm.joints[i].joint,
        "a flexible joint whose link side has an inertia about its axis",
        f"the mass matrix is singular (smallest eigenvalue {w[0]:.3g}): the link side of "
        f"{fm.joints[i].joint!r} turns without kinetic energy, e.g. a 'paper' link (its mass a "
        "point at the tip) between two flexible joints; give its links a model with the "
        "rod's inertia (beam, beam2, beam2c, precise) or inertia of their own",
    )
