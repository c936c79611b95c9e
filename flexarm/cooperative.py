"""Two flexible arms holding one rigid object (paper sections 2-4).

:class:`CooperativeSystem` joins two flexible-arm URDFs into one Pinocchio
model (names prefixed ``arm1_`` / ``arm2_``) and attaches the object.

**How the object enters.** As in eq. (20), the object is not a free body: its
dynamics (eq. 12) are shared between the arms, half of its inertia rigidly
attached to each hand at the object frame. When the grasp is closed both halves
move together, so the pair carries exactly the object's Newton-Euler wrench
:math:`f_a = \\Psi_a \\dot s_a + h_a + g_a`, and the multiplier of the
closed-chain constraint :math:`A = [J_{b1}, -J_{b2}]` (eq. 17) is the internal
force :math:`f_r` of eq. (5):
:math:`f_{b1} = \\tfrac12 f_a + f_r`, :math:`f_{b2} = \\tfrac12 f_a - f_r`
(eq. 4). :mod:`flexarm.reference` builds the independent formulation (object as
a free-flyer welded to both hands) used to check this one.

Frames: ``arm{i}_<grasp frame>`` is hand *i*'s grasp frame :math:`\\Sigma_{hi}`;
``arm{i}_object`` is the object frame :math:`\\Sigma_{bi}` carried by hand *i*
(the tip of the virtual stick, eq. 1). With a rigid grasp
:math:`\\Sigma_{b1} = \\Sigma_{b2} = \\Sigma_a`.

The system has no grasp model of its own: this welded model is the rigid
plant and the kinematics every law sees; the compliant grasp
(:mod:`flexarm.contact`, the object a free body held by friction) is chosen
where a run chooses its plant (``run_experiment(system, plant="compliant")``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import GraspError, InvalidInputError, SingularityError
from .frames import frame_id
from .input_checks import check_positive
from .joint_dynamics import DEFAULT_FRICTION_BAND
from .joints import check_configuration
from .model import FlexibleModel
from .rigid_object import RigidObject, box_between_hands
from .urdf_combine import combine_urdfs

__all__ = [
    "DIRECTIONS",
    "ArmInfo",
    "CooperativeSystem",
    "RigidObject",
    "box_between_hands",
    "combine_urdfs",
]

#: Names of the six constraint directions (world-aligned, at the object frame).
DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class ArmInfo:
    """Indices and frames of one arm inside the combined model.

    Attributes:
        prefix: Name prefix of the arm's joints, links and frames.
        hand_frame: Frame id of the hand's grasp frame :math:`\\Sigma_{hi}`.
        object_frame: Frame id of the object frame carried by the hand.
        hand_joint: Id of the joint that carries the hand.
        theta_idx_v: Indices in ``v`` of this arm's actuated joints.
        e_idx_v: Indices in ``v`` of this arm's deflections.
        idx_v: All of this arm's indices in ``v``.
        idx_q: All of this arm's indices in ``q``.
    """

    prefix: str
    hand_frame: int
    object_frame: int
    hand_joint: int
    theta_idx_v: np.ndarray
    e_idx_v: np.ndarray
    idx_v: np.ndarray
    idx_q: np.ndarray


def _check_arguments(urdfs, base_placements, hand_frames, obj, constrained) -> None:
    """Two arms, a :class:`RigidObject`, distinct constrained directions."""
    if len(urdfs) != 2 or len(base_placements) != 2 or len(hand_frames) != 2:
        raise InvalidInputError("urdfs", len(urdfs), "two arms (urdfs, bases, hand frames)")
    if not isinstance(obj, RigidObject):
        raise InvalidInputError("obj", obj, "a RigidObject")
    bad = [c for c in constrained if c not in DIRECTIONS]
    if bad or not constrained or len(set(constrained)) != len(constrained):
        raise InvalidInputError(
            "constrained", tuple(constrained), f"distinct names out of {DIRECTIONS}"
        )


class CooperativeSystem:
    """Two flexible arms and the rigid object they hold.

    Args:
        urdfs: The two arms' flexible URDFs (paths or XML text; the same file
            twice is fine).
        base_placements: ``transform_base_to_world`` of each arm.
        hand_frames: Name of the grasp frame in each arm's URDF (unprefixed).
        obj: The object.
        q0: A configuration of the combined model in which the hands are at the
            object's grasp points [rad, m].
        armature: Reflected rotor inertia per (prefixed) joint name [kg m^2].
        gravity: World gravity [m/s^2], default ``(0, 0, -9.81)``.
        constrained: Directions of the grasp constraint, a subset of
            :data:`DIRECTIONS` (default: all six, a rigid weld).
        grasp_tolerance: Largest accepted closure error of ``q0``, [m] and [rad].
        singular_threshold: ``q0`` is rejected as singular when, for either arm,
            the smallest of the singular values of its joint Jacobian
            :math:`J_{bi\\theta}` that are non-zero at a generic configuration
            falls below this fraction of the largest.
        joint_dynamics: Apply the URDFs' joint damping and Coulomb friction
            (:mod:`flexarm.joint_dynamics`; on by default when they give any).
        friction_band: Coulomb regularisation band [rad/s or m/s].
        locked: Joints kept rigid, prefixed name to value [rad or m]
            (:func:`flexarm.joints.lock_joints`); ``q0`` is then a
            configuration of the reduced model.

    Raises:
        GraspError: the hands are not at the grasp points at ``q0`` (the message
            gives the error in metres and radians).
        SingularityError: an arm is at a singular posture at ``q0``.
        InvalidInputError: ``q0`` outside the joint limits or with a continuous
            joint's coordinates off the unit circle (:func:`flexarm.joints.check_configuration`).
    """

    def __init__(
        self,
        urdfs: Sequence[str | Path],
        base_placements: Sequence[pin.SE3],
        hand_frames: Sequence[str],
        obj: RigidObject,
        q0,
        armature: Mapping[str, float] | None = None,
        gravity: Sequence[float] | None = None,
        constrained: Sequence[str] = DIRECTIONS,
        grasp_tolerance: float = 1e-6,
        singular_threshold: float = 1e-3,
        joint_dynamics: bool = True,
        friction_band: float = DEFAULT_FRICTION_BAND,
        locked: Mapping[str, float] | None = None,
    ):
        _check_arguments(urdfs, base_placements, hand_frames, obj, constrained)
        self.prefixes = ("arm1_", "arm2_")
        self.urdf = combine_urdfs(urdfs, base_placements, self.prefixes)
        self.locked = dict(locked or {})
        self.fmodel = FlexibleModel.from_urdf(
            self.urdf,
            armature=armature,
            gravity=gravity,
            joint_dynamics=joint_dynamics,
            friction_band=friction_band,
            locked=self.locked,
        )
        self.object = obj
        self.constrained_idx = np.array([DIRECTIONS.index(c) for c in constrained], dtype=int)
        self.base_placements = tuple(base_placements)
        self.arms = tuple(
            self._attach_half(i, prefix, hand)
            for i, (prefix, hand) in enumerate(zip(self.prefixes, hand_frames, strict=True))
        )
        model = self.fmodel.model
        self.q0 = check_configuration(model, self.fmodel.check_q(q0, "q0"), "q0").copy()
        pos_err, rot_err = self.grasp_error(self.q0)
        tol = check_positive("grasp_tolerance", grasp_tolerance)
        if pos_err > tol or rot_err > tol:
            raise GraspError(
                f"the grasp does not close at q0: hands are {pos_err:.3e} m and "
                f"{rot_err:.3e} rad from the object's grasp points (tolerance {tol:g})",
                pos_err,
                rot_err,
            )
        self._check_singularity(check_positive("singular_threshold", singular_threshold))

    def _attach_half(self, i: int, prefix: str, hand: str) -> ArmInfo:
        """Half the object on hand ``i`` at its object frame (eq. 20), and the arm's indices."""
        model, obj = self.fmodel.model, self.object
        hf = frame_id(model, prefix + hand, f"hand_frames[{i}]")
        frame = model.frames[hf]
        jid = frame.parentJoint
        # transform_object_to_joint = transform_hand_to_joint * transform_object_to_hand
        joint_M_obj = frame.placement * obj.grasp_placements[i].inverse()
        half = pin.Inertia(0.5 * obj.mass, np.zeros(3), 0.5 * obj.inertia)
        model.appendBodyToJoint(jid, half, joint_M_obj)
        of = model.addFrame(
            pin.Frame(f"{prefix}object", jid, hf, joint_M_obj, pin.FrameType.OP_FRAME)
        )
        idx_v, idx_q = [], []
        for j in range(1, model.njoints):
            if model.names[j].startswith(prefix):
                jm = model.joints[j]
                idx_v += list(range(jm.idx_v, jm.idx_v + jm.nv))
                idx_q += list(range(jm.idx_q, jm.idx_q + jm.nq))
        idx_v = np.array(idx_v, dtype=int)
        return ArmInfo(
            prefix=prefix,
            hand_frame=hf,
            object_frame=of,
            hand_joint=jid,
            theta_idx_v=np.intersect1d(idx_v, self.fmodel.theta_idx_v),
            e_idx_v=np.intersect1d(idx_v, self.fmodel.e_idx_v),
            idx_v=idx_v,
            idx_q=np.array(idx_q, dtype=int),
        )

    def _arm_jacobian_singular_values(self, q) -> list[np.ndarray]:
        model = self.model
        data = model.createData()
        pin.computeJointJacobians(model, data, q)
        out = []
        for arm in self.arms:
            J = pin.getFrameJacobian(model, data, arm.object_frame, pin.LOCAL_WORLD_ALIGNED)
            out.append(np.linalg.svd(J[:, arm.theta_idx_v], compute_uv=False))
        return out

    def _check_singularity(self, threshold: float) -> None:
        # The generic rank comes from a random configuration (Pinocchio's own
        # seeded generator is not used: a fixed seed keeps construction repeatable).
        rng = np.random.default_rng(0)
        dv = np.zeros(self.nv)
        dv[self.fmodel.theta_idx_v] = rng.uniform(-1.0, 1.0, self.fmodel.n_theta)
        q_generic = pin.integrate(self.model, self.q0, dv)
        generic = self._arm_jacobian_singular_values(q_generic)
        at_q0 = self._arm_jacobian_singular_values(self.q0)
        for i, (sg, s0) in enumerate(zip(generic, at_q0, strict=True)):
            rank = int(np.sum(sg > 1e-9 * max(sg[0], 1e-12)))
            ratio = s0[rank - 1] / s0[0] if s0[0] > 0 else 0.0
            if ratio < threshold:
                raise SingularityError(
                    f"arm {i + 1} is singular at q0: sigma_{rank}/sigma_1 of its joint "
                    f"Jacobian is {ratio:.2e} (threshold {threshold:g})"
                )

    # ------------------------------------------------------------------ queries
    @property
    def model(self) -> pin.Model:
        """The combined Pinocchio model (both arms, half the object on each hand)."""
        return self.fmodel.model

    @property
    def nq(self) -> int:
        return self.fmodel.nq

    @property
    def nv(self) -> int:
        return self.fmodel.nv

    @property
    def n_constraints(self) -> int:
        """Number of constrained directions (rows of A)."""
        return int(self.constrained_idx.size)

    def grasp_error(self, q) -> tuple[float, float]:
        """Distance [m] and angle [rad] between each hand and its grasp point (max of both)."""
        q = self.fmodel.check_q(q)
        model = self.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        pos, rot = 0.0, 0.0
        for i, arm in enumerate(self.arms):
            target = self.object.placement * self.object.grasp_placements[i]
            err = target.inverse() * data.oMf[arm.hand_frame]
            pos = max(pos, float(np.linalg.norm(err.translation)))
            rot = max(rot, float(np.linalg.norm(pin.log3(err.rotation))))
        return pos, rot

    def arm_names(self, i: int) -> list[str]:
        """Joint names of arm ``i`` (0 or 1), in ``v`` order."""
        model = self.model
        return [
            model.names[j]
            for j in range(1, model.njoints)
            if model.names[j].startswith(self.prefixes[i])
        ]
