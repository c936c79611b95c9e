"""The state object: owns ``q``, ``v`` and the Pinocchio data of a system.

:class:`SystemState` runs the Pinocchio passes once per :meth:`update`
(``computeAllTerms``: mass matrix, nonlinear effects, joint Jacobians, placements
and the zero-acceleration bias) and caches what the rest of flexarm reads: the
mass matrix, the frame Jacobians of both hands and both object frames, their
bias accelerations and the closure error of the grasp.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from .cooperative import CooperativeSystem
from .exceptions import InvalidInputError

__all__ = ["SystemState"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@functools.lru_cache(maxsize=8)
def _strict_lower(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.tril_indices(n, -1)``, made once per size (read-only)."""
    rows, cols = np.tril_indices(n, -1)
    rows.flags.writeable = False
    cols.flags.writeable = False
    return rows, cols


class SystemState:
    """Kinematic and dynamic quantities of a cooperative system at ``(q, v)``.

    Attributes (valid after :meth:`update`):
        q: Configuration [rad, m].
        v: Velocity [rad/s, m/s].
        M: Joint-space mass matrix (symmetric) [kg, kg m^2].
        nle: Coriolis, centrifugal and gravity terms :math:`h + g` [N, N m].
        J_object: The two object-frame Jacobians :math:`J_{bi}`, world-aligned
            at the object frame, ``(2, 6, nv)``.
        J_hand: The two hand-frame Jacobians :math:`J_{hi}`, ``(2, 6, nv)``
            (computed on first use after an update).
        bias_object: :math:`\\dot J_{bi}\\dot q`, classical accelerations of the
            object frames at zero :math:`\\ddot q`, ``(2, 6)`` [m/s^2, rad/s^2].
        transform_object_to_world: Poses of the two object frames.
        transform_hand_to_world: Poses of the two hand frames (on first use).
    """

    def __init__(self, system: CooperativeSystem, q=None, v=None):
        if not isinstance(system, CooperativeSystem):
            raise InvalidInputError("system", system, "a CooperativeSystem")
        self.system = system
        self.model = system.model
        self.data = self.model.createData()
        self._object_frames = [a.object_frame for a in system.arms]
        self._hand_frames = [a.hand_frame for a in system.arms]
        self._lower = _strict_lower(system.nv)
        self._e_idx_q = system.fmodel.e_idx_q
        self.J_object = np.zeros((2, 6, system.nv))
        self.bias_object = np.zeros((2, 6))
        self.transform_object_to_world = [pin.SE3.Identity(), pin.SE3.Identity()]
        self._hand = None
        self._closure = None
        self.update(system.q0 if q is None else q, np.zeros(system.nv) if v is None else v)

    def update(self, q, v, check: bool = True) -> None:
        """Set ``(q, v)`` and run the Pinocchio passes once.

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Velocity, shape ``(nv,)``.
            check: Validate shapes and finiteness (set ``False`` only in inner
                loops that produced ``q`` and ``v`` themselves).
        """
        fm = self.system.fmodel
        if check:
            q = fm.check_q(q)
            v = fm.check_v(v)
        self.q = q
        self.v = v
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        # computeAllTerms fills the upper triangle of M only.
        M = data.M.copy()
        M[self._lower] = M.T[self._lower]
        self.M = M
        self.nle = data.nle.copy()
        for i, of in enumerate(self._object_frames):
            self.J_object[i] = pin.getFrameJacobian(model, data, of, _LWA)
            self.bias_object[i] = pin.getFrameClassicalAcceleration(model, data, of, _LWA).vector
            self.transform_object_to_world[i] = pin.updateFramePlacement(model, data, of).copy()
        self._hand = None
        self._closure = None

    def _hand_terms(self):
        if self._hand is None:
            model, data = self.model, self.data
            J = np.array([pin.getFrameJacobian(model, data, f, _LWA) for f in self._hand_frames])
            T = [pin.updateFramePlacement(model, data, f).copy() for f in self._hand_frames]
            self._hand = (J, T)
        return self._hand

    @property
    def J_hand(self) -> np.ndarray:
        """The two hand-frame Jacobians :math:`J_{hi}`, world-aligned, ``(2, 6, nv)``."""
        return self._hand_terms()[0]

    @property
    def transform_hand_to_world(self) -> list:
        """Poses of the two hand (grasp) frames."""
        return self._hand_terms()[1]

    # ------------------------------------------------------------ derived terms
    def object_twists(self) -> np.ndarray:
        """Twists :math:`s_{bi} = J_{bi}\\dot q` of the two object frames, ``(2, 6)``."""
        return self.J_object @ self.v

    def closure_error(self) -> np.ndarray:
        """Grasp closure error :math:`c(q)` over all six directions.

        .. math::

            c = \\begin{bmatrix} p_{b1} - p_{b2} \\\\ \\log(R_{b1} R_{b2}^T) \\end{bmatrix}

        [m, rad]; its time derivative is :math:`(J_{b1} - J_{b2})\\dot q` near closure.
        """
        if self._closure is None:
            T1, T2 = self.transform_object_to_world
            self._closure = np.concatenate(
                [T1.translation - T2.translation, pin.log3(T1.rotation @ T2.rotation.T)]
            )
        return self._closure

    def spring_force(self) -> np.ndarray:
        """Generalised spring and structural damping force [N]."""
        return self.system.fmodel.spring_force(self.q, self.v)

    def energy(self) -> float:
        """Total energy: kinetic + gravity + spring [J] (object included)."""
        kinetic = 0.5 * float(self.v @ self.M @ self.v)
        gravity = float(pin.computePotentialEnergy(self.model, self.data, self.q))
        return kinetic + gravity + self.system.fmodel.spring_energy(self.q)
