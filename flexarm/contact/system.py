"""The compliant grasp: the object as a free body touched by two contact patches.

:class:`CompliantSystem` rebuilds a :class:`~flexarm.cooperative.CooperativeSystem`
with the object as a free-flyer of its own (six coordinates appended after the
arms', as in :mod:`flexarm.reference`) and no weld: each hand acts on it only
through its :class:`~flexarm.contact.patch.ContactPatch` and the law of
:mod:`flexarm.contact.friction`. The arms' coordinates keep the indices they
have in the rigid system, so a rigid :class:`~flexarm.state.SystemState` of
the same arms (for the controller's kinematics) takes ``q[:n_arm_q]`` as is.

**Patch kinematics.** With :math:`T_o` the object's copy of patch frame *i*
and :math:`T_h` the hand's copy (both world poses),

.. math::

    d = \\begin{bmatrix} R_o^T (p_h - p_o) \\\\ \\log(R_o^T R_h) \\end{bmatrix}, \\qquad
    \\dot d = J_d \\dot q, \\quad
    J_d = \\begin{bmatrix} R_o^T (J_{h,v} - J_{o,v} + [p_h - p_o]_\\times J_{o,\\omega}) \\\\
    J_{log}\\, R_h^T (J_{h,\\omega} - J_{o,\\omega}) \\end{bmatrix}

(Jacobians world-aligned at the frame origins; :math:`J_{log}` is Pinocchio's
``Jlog3``), and the patch wrench :math:`w` acts on the dynamics as the
generalised force :math:`-J_d^T w` (exactly :math:`-\\partial V/\\partial q` for
the elastic part, so energy is conserved when nothing dissipates).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..cooperative import CooperativeSystem
from ..exceptions import InvalidInputError
from ..free_flyer import free_flyer_model
from .friction import patch_energy, patch_wrench
from .patch import ContactParameters, ContactPatch, default_patches

__all__ = ["CompliantState", "CompliantSystem", "ContactForces"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _cross(a, b) -> np.ndarray:
    """``np.cross`` of two 3-vectors without its axis handling (hot path)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class CompliantSystem:
    """Two arms and a free object held by friction (see the module docstring).

    Args:
        system: The cooperative system whose arms, object, gravity, locked
            joints and joint friction are used.
        params: Contact parameters (default
            :class:`~flexarm.contact.patch.ContactParameters()`, the paper's).
        patches: The two patches (default
            :func:`~flexarm.contact.patch.default_patches` of the object).
    """

    def __init__(
        self,
        system: CooperativeSystem,
        params: ContactParameters | None = None,
        patches: tuple[ContactPatch, ContactPatch] | None = None,
    ):
        if not isinstance(system, CooperativeSystem):
            raise InvalidInputError("system", system, "a CooperativeSystem")
        if params is None:
            params = ContactParameters()
        if not isinstance(params, ContactParameters):
            raise InvalidInputError("params", params, "a ContactParameters")
        patches = default_patches(system.object) if patches is None else tuple(patches)
        if len(patches) != 2 or not all(isinstance(p, ContactPatch) for p in patches):
            raise InvalidInputError("patches", patches, "two ContactPatch")
        self.system = system
        self.params = params
        self.patches = patches
        ff = free_flyer_model(system)
        model = ff.model
        self.n_arm_q, self.n_arm_v = ff.arms.model.nq, ff.arms.model.nv
        self.object_joint = ff.object_joint
        hand_patch, object_patch = [], []
        for i, (arm, patch) in enumerate(zip(system.arms, patches, strict=True)):
            hand = model.frames[ff.hand_frames[i]]
            hand_patch.append(
                model.addFrame(
                    pin.Frame(
                        f"{arm.prefix}patch",
                        hand.parentJoint,
                        hand.placement * patch.transform_patch_to_hand,
                        pin.FrameType.OP_FRAME,
                    )
                )
            )
            object_patch.append(
                model.addFrame(
                    pin.Frame(
                        f"object_patch{i + 1}",
                        self.object_joint,
                        patch.transform_patch_to_object,
                        pin.FrameType.OP_FRAME,
                    )
                )
            )
        self.hand_frames = ff.hand_frames
        self.hand_patch_frames = tuple(hand_patch)
        self.object_patch_frames = tuple(object_patch)
        self.model = model
        self.arms = ff.arms  # springs, theta/e index sets (arm part of v)

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def configuration(self, q_arms, transform_object_to_world: pin.SE3) -> np.ndarray:
        """Full ``q``: the arms' coordinates followed by the object's pose."""
        return np.concatenate([q_arms, pin.SE3ToXYZQUAT(transform_object_to_world)])


class ContactForces(NamedTuple):
    """The contact wrenches at one state.

    Attributes:
        patch_wrench: Wrench each hand exerts on the object, patch axes, ``(2, 6)``
            [N, N m] (order ``n, t1, t2, phi_n, phi_t1, phi_t2``).
        normal_force: :math:`F_{n1}, F_{n2}` [N].
        closed: Whether each contact is closed.
        stick: Whether each contact sticks.
        generalized: Generalised force of the contacts on the system ``(nv,)``.
        f_h: The wrenches world-aligned at the hand frames (the wrist sensors),
            ``(2, 6)`` [N, N m].
    """

    patch_wrench: np.ndarray
    normal_force: np.ndarray
    closed: np.ndarray
    stick: np.ndarray
    generalized: np.ndarray
    f_h: np.ndarray


class CompliantState:
    """``(q, v)``, the patch anchors and the Pinocchio terms of a compliant system.

    Attributes (after :meth:`update`): ``q``, ``v``, ``M`` (full, symmetric),
    ``nle``, ``d`` (patch displacements ``(2, 6)``), ``J_d`` (``(2, 6, nv)``),
    ``d_dot``, ``on_face`` (``(2,)``: the hand is still on the object's face),
    ``rotation_patch_to_world`` (the object's patch axes, ``(2, 3, 3)``),
    ``offset_hand_to_patch`` (from the hand frame to the hand's patch origin,
    world, ``(2, 3)`` [m]), ``anchor`` (``(2, 6)``, changed only by the integrators and
    :meth:`set_anchor`), ``transform_object_to_world``.
    """

    def __init__(self, csystem: CompliantSystem, q, v=None, anchor=None):
        self.csystem = csystem
        self.model = csystem.model
        self.data = self.model.createData()
        self._lower = np.tril_indices(csystem.nv, -1)
        self.d = np.zeros((2, 6))
        self.J_d = np.zeros((2, 6, csystem.nv))
        self._block = np.zeros((6, 6))
        self.offset_hand_to_patch = np.zeros((2, 3))
        self.rotation_patch_to_world = np.zeros((2, 3, 3))
        self._forces = None
        self.set_anchor(np.zeros((2, 6)) if anchor is None else anchor)
        self.update(q, np.zeros(csystem.nv) if v is None else v)

    def update(self, q, v, check: bool = True) -> None:
        """Set ``(q, v)`` and run the Pinocchio passes once."""
        if check:
            q = np.asarray(q, dtype=float)
            v = np.asarray(v, dtype=float)
            if q.shape != (self.csystem.nq,) or not np.all(np.isfinite(q)):
                raise InvalidInputError("q", q, f"a finite vector of shape ({self.csystem.nq},)")
            if v.shape != (self.csystem.nv,) or not np.all(np.isfinite(v)):
                raise InvalidInputError("v", v, f"a finite vector of shape ({self.csystem.nv},)")
        self.q, self.v = q, v
        model, data, cs = self.model, self.data, self.csystem
        pin.computeAllTerms(model, data, q, v)
        M = data.M.copy()
        M[self._lower] = M.T[self._lower]
        self.M = M
        self.nle = data.nle.copy()
        self.transform_object_to_world = data.oMi[cs.object_joint].copy()
        for i in range(2):
            Th = pin.updateFramePlacement(model, data, cs.hand_patch_frames[i])
            To = pin.updateFramePlacement(model, data, cs.object_patch_frames[i])
            Jh = pin.getFrameJacobian(model, data, cs.hand_patch_frames[i], _LWA)
            Jo = pin.getFrameJacobian(model, data, cs.object_patch_frames[i], _LWA)
            Ro, Rh = To.rotation, Th.rotation
            r = Th.translation - To.translation
            R_rel = Ro.T @ Rh
            self.d[i, :3] = Ro.T @ r
            self.d[i, 3:] = pin.log3(R_rel)
            J = Jh - Jo
            J[:3] += pin.skew(r) @ Jo[3:]
            B = self._block
            B[:3, :3] = Ro.T
            B[3:, 3:] = pin.Jlog3(R_rel) @ Rh.T
            np.matmul(B, J, out=self.J_d[i])
            Tg = pin.updateFramePlacement(model, data, cs.hand_frames[i])
            self.offset_hand_to_patch[i] = Th.translation - Tg.translation
            self.rotation_patch_to_world[i] = Ro
        self.d_dot = self.J_d @ v
        self.on_face = np.array([cs.patches[i].on_face(self.d[i]) for i in range(2)])
        self._forces = None

    @property
    def anchor(self) -> np.ndarray:
        """The patch anchors ``(2, 6)`` [m, rad] (assign a new array to change them)."""
        return self._anchor

    @anchor.setter
    def anchor(self, value) -> None:
        self._anchor = value
        self._forces = None

    def set_anchor(self, anchor) -> None:
        """Replace the patch anchors ``(2, 6)`` [m, rad] (checked)."""
        a = np.array(anchor, dtype=float)
        if a.shape != (2, 6) or not np.all(np.isfinite(a)):
            raise InvalidInputError("anchor", a, "a finite (2, 6) array [m, rad]")
        self.anchor = a

    def contact_forces(self) -> ContactForces:
        """Patch wrenches, their generalised force and the wrist-sensor wrenches (cached)."""
        if self._forces is None:
            self._forces = self._contact_forces()
        return self._forces

    def _contact_forces(self) -> ContactForces:
        cs = self.csystem
        W = np.zeros((2, 6))
        fn = np.zeros(2)
        closed = np.zeros(2, dtype=bool)
        stick = np.zeros(2, dtype=bool)
        f_h = np.zeros((2, 6))
        gen = np.zeros(cs.nv)
        for i in range(2):
            if not self.on_face[i]:
                continue
            pw = patch_wrench(cs.params, self.d[i], self.d_dot[i], self.anchor[i])
            W[i], fn[i], closed[i], stick[i] = pw
            if not pw.closed:
                continue
            gen -= self.J_d[i].T @ pw.wrench
            lever, Ro = self.offset_hand_to_patch[i], self.rotation_patch_to_world[i]
            force = Ro @ pw.wrench[:3]
            moment = Ro @ pw.wrench[3:]
            # Move from the patch origin (on the hand) to the hand frame origin.
            f_h[i, :3] = force
            f_h[i, 3:] = moment + _cross(lever, force)
        return ContactForces(W, fn, closed, stick, gen, f_h)

    def contact_energy(self) -> float:
        """Elastic energy stored in the two patches [J]."""
        p = self.csystem.params
        return sum(patch_energy(p, self.d[i], self.anchor[i]) for i in range(2) if self.on_face[i])

    def energy(self) -> float:
        """Kinetic + gravity + arm springs + patch springs [J]."""
        kinetic = 0.5 * float(self.v @ self.M @ self.v)
        gravity = float(pin.computePotentialEnergy(self.model, self.data, self.q))
        arms = self.csystem.arms
        e = self.q[arms.e_idx_q] - arms.e_rest
        springs = 0.5 * float(e @ (arms.K_ee @ e))
        return kinetic + gravity + springs + self.contact_energy()
