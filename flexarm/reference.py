"""An independent formulation of the closed chain, for checking flexarm's.

The object is a free-flyer body of its own, welded to each hand by a
``pin.RigidConstraintModel`` (6D, ``LOCAL``), and the dynamics are solved by
Pinocchio's ``constraintDynamics``. No part of flexarm's KKT path (half-object
bodies, virtual sticks, the ProxSuite solve) is used here. Rank-deficient welds
(planar arms) are handled by Pinocchio's proximal iterations (``mu > 0``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .cooperative import CooperativeSystem
from .free_flyer import free_flyer_model
from .state import SystemState

__all__ = ["FreeFlyerReference", "ReferenceDynamics"]


class ReferenceDynamics(NamedTuple):
    """Result of :meth:`FreeFlyerReference.forward_dynamics`.

    Attributes:
        ddq: Accelerations of the arm coordinates (same order as the system's ``v``).
        ddq_object: Object acceleration (spatial, ``LOCAL``).
        f_b: Wrench each hand exerts on the object, world-aligned at the object
            frame, ``(2, 6)`` [N, N m].
    """

    ddq: np.ndarray
    ddq_object: np.ndarray
    f_b: np.ndarray


class FreeFlyerReference:
    """The cooperative system rebuilt with the object as a free-flyer.

    Args:
        system: The system to mirror.
        mu: Proximal regularisation of ``constraintDynamics`` (needed when the
            welds are rank-deficient).
        accuracy: Proximal accuracy.
        max_iter: Proximal iteration limit.
    """

    def __init__(self, system: CooperativeSystem, mu=1e-9, accuracy=1e-12, max_iter=100):
        self.system = system
        ff = free_flyer_model(system)
        model = ff.model
        self.n_arm_q, self.n_arm_v = ff.arms.model.nq, ff.arms.model.nv
        obj = system.object
        self.object_joint = ff.object_joint
        self.model = model
        self.data = model.createData()
        self.fmodel = ff.arms
        cms = pin.StdVec_RigidConstraintModel()
        for i, hand in enumerate(ff.hand_frames):
            frame = model.frames[hand]
            cm = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                model,
                frame.parentJoint,
                frame.placement,
                self.object_joint,
                obj.grasp_placements[i],
                pin.ReferenceFrame.LOCAL,
            )
            cms.append(cm)
        self.constraint_models = cms
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        for cm in cms:
            self.constraint_datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, cms, self.constraint_datas)
        self.prox = pin.ProximalSettings(accuracy, mu, max_iter)
        self._state = SystemState(system)

    def configuration(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Free-flyer ``(q, v)`` for a system state: the object follows hand 1."""
        st = self._state
        st.update(q, v)
        T = st.transform_object_to_world[0]
        twist = st.J_object[0] @ v  # world-aligned at the object frame
        R = T.rotation
        v_local = np.concatenate([R.T @ twist[:3], R.T @ twist[3:]])
        q_obj = pin.SE3ToXYZQUAT(T)
        return np.concatenate([q, q_obj]), np.concatenate([v, v_local])

    def tau(self, q, v, tau_theta, damping: bool = True) -> np.ndarray:
        """Generalised force on the free-flyer model (joints, joint friction, springs, object 0)."""
        f = self.fmodel.spring_force(q, v if damping else np.zeros(self.n_arm_v))
        f[self.fmodel.theta_idx_v] += tau_theta
        jd = self.system.fmodel.joint_dynamics  # URDF joint friction, as the system has it
        if jd is not None:
            f[self.fmodel.theta_idx_v] += jd.torque(np.asarray(v)[self.fmodel.theta_idx_v])
        return np.concatenate([f, np.zeros(6)])

    def forward_dynamics(self, q, v, tau_theta, damping: bool = True) -> ReferenceDynamics:
        """Solve with ``pin.constraintDynamics``."""
        qf, vf = self.configuration(q, v)
        tau = self.tau(q, v, tau_theta, damping)
        ddq = pin.constraintDynamics(
            self.model,
            self.data,
            qf,
            vf,
            tau,
            self.constraint_models,
            self.constraint_datas,
            self.prox,
        )
        # Forces: lambda of each weld, LOCAL at the hand's grasp frame (on joint1 = hand).
        f_b = np.zeros((2, 6))
        T_obj = self.data.oMi[self.object_joint]
        forces = self.data.lambda_c.reshape(2, 6) if self.data.lambda_c.size == 12 else None
        for i, cm in enumerate(self.constraint_models):
            lam = forces[i] if forces is not None else np.zeros(6)
            T_hand = self.data.oMi[cm.joint1_id] * cm.joint1_placement
            # Force on the hand (joint1) in its LOCAL frame; the hand exerts the opposite
            # on the object. Express it world-aligned at the object frame.
            f_local = pin.Force(-lam)
            f_world = T_hand.act(f_local)  # world frame, about the world origin
            f_at_obj = pin.SE3(np.eye(3), T_obj.translation).actInv(f_world)
            f_b[i] = f_at_obj.vector
        return ReferenceDynamics(ddq[: self.n_arm_v].copy(), ddq[self.n_arm_v :].copy(), f_b)
