"""The state object: owns ``q``, ``v`` and the Pinocchio data of a system.

:class:`SystemState` runs the Pinocchio passes once per :meth:`update`
(``computeAllTerms``: mass matrix, nonlinear effects, joint Jacobians, placements
and the zero-acceleration bias) and caches what the rest of flexarm reads: the
mass matrix, the frame Jacobians of both hands and both object frames, their
bias accelerations and the closure error of the grasp. The object frames'
Jacobians and placements are read at each update; the mass matrix, the
nonlinear terms, the bias accelerations and the hands' terms on first use (the
physics step, :mod:`flexarm.python_step`, needs none of them as arrays).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from .cooperative import CooperativeSystem
from .exceptions import InvalidInputError

__all__ = ["SystemState", "closure_of", "object_frame_terms", "step_pass"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_WORLD = pin.Convention.WORLD


@functools.lru_cache(maxsize=8)
def _strict_lower(n: int) -> np.ndarray:
    """The strictly lower triangle of an ``(n, n)`` matrix as a mask, made once per size."""
    mask = np.tri(n, n, -1, dtype=bool)
    mask.flags.writeable = False
    return mask


class SystemState:
    """Kinematic and dynamic quantities of a cooperative system at ``(q, v)``.

    Attributes (valid after :meth:`update`):
        q: Configuration [rad, m].
        v: Velocity [rad/s, m/s].
        M: Joint-space mass matrix (symmetric) [kg, kg m^2].
        nle: Coriolis, centrifugal and gravity terms :math:`h + g` [N, N m].
        J_object: The two object-frame Jacobians :math:`J_{bi}`, world-aligned
            at the object frame, ``(2, 6, nv)`` (stacked on first use).
        object_jacobians: The same two, as a pair of ``(6, nv)`` arrays.
        J_hand: The two hand-frame Jacobians :math:`J_{hi}`, ``(2, 6, nv)``
            (computed on first use after an update).
        bias_object: :math:`\\dot J_{bi}\\dot q`, classical accelerations of the
            object frames at zero :math:`\\ddot q`, ``(2, 6)`` [m/s^2, rad/s^2].
        transform_object_to_world: Poses of the two object frames (a pair of ``pin.SE3``).
        transform_hand_to_world: Poses of the two hand frames (on first use).
    """

    def __init__(self, system: CooperativeSystem, q=None, v=None):
        if not isinstance(system, CooperativeSystem):
            raise InvalidInputError("system", system, "a CooperativeSystem")
        self.system = system
        self.model = system.model
        self.data = self.model.createData()
        self._object_frames = tuple(a.object_frame for a in system.arms)
        self._hand_frames = [a.hand_frame for a in system.arms]
        self._lower = _strict_lower(system.nv)
        self._e_idx_q = system.fmodel.e_idx_q
        n = system.nv
        self._tree_M = self.data.M  # Pinocchio's M (upper triangle), a view
        self._tree_M_diag = self._tree_M.T.reshape(-1)[:: n + 1]
        self._M = self._nle = None
        self._stale = False
        self._bias = np.zeros((2, 6))
        self._hand = None
        self._closure = None
        self._bias_valid = False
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
        pin.computeAllTerms(self.model, self.data, q, v)
        self._stale = False
        self._read_pass()

    def set_stepped(self, q, v, object_jacobians, transforms, closure) -> None:
        """Take ``(q, v)`` and the terms of the physics step's pass that ran at it (unchecked).

        For :meth:`flexarm.python_step.DirectStep.advance`: :func:`step_pass` ran on
        :attr:`data` at ``(q, v)``, no more. The mass matrix, the joints' placements and Jacobians, hence
        the object frames' Jacobians and placements, are :meth:`update`'s bit for
        bit; :math:`h + g` (``data.nle``, which the next step reads) to rounding.
        Every other term (:attr:`M`, :attr:`nle`, :attr:`bias_object`, the hands')
        is read through :meth:`update`'s pass, run again on first use.

        Args:
            q, v: The configuration and velocity the pass ran at.
            object_jacobians: The object frames' Jacobians ``(J_b1, J_b2)`` of the pass.
            transforms: Their placements ``(T_b1, T_b2)`` (``pin.SE3``, ``data.oMf``'s).
            closure: :func:`closure_of` the placements, or ``None`` (made on first use).
        """
        self.q = q
        self.v = v
        self._stale = True
        self.object_jacobians = object_jacobians
        self.transform_object_to_world = transforms
        self._M = self._nle = self._J_object = self._hand = None
        self._closure = closure
        self._bias_valid = False

    def _read_pass(self) -> None:
        """The object frames' terms of the last pass; the rest read on first use."""
        J1, J2, T1, T2 = object_frame_terms(self.model, self.data, self._object_frames)
        self.object_jacobians = (J1, J2)
        self.transform_object_to_world = (T1, T2)
        self._M = self._nle = self._J_object = self._hand = self._closure = None
        self._bias_valid = False

    @property
    def object_frames(self) -> tuple[int, int]:
        """The two object frames' indices in the model (the grasp's, eqs. 17-18)."""
        return self._object_frames

    @property
    def J_object(self) -> np.ndarray:
        """The two object-frame Jacobians :math:`J_{bi}` stacked, ``(2, 6, nv)`` (made on first use)."""
        if self._J_object is None:
            self._J_object = np.array(self.object_jacobians)
        return self._J_object

    @property
    def M(self) -> np.ndarray:
        """Joint-space mass matrix at ``q`` (symmetric) [kg, kg m^2]."""
        if self._M is None:
            self._restore()
            M = self._tree_M.copy()  # computeAllTerms fills the upper triangle only
            np.copyto(M, M.T, where=self._lower)
            self._M = M
        return self._M

    @property
    def nle(self) -> np.ndarray:
        """Coriolis, centrifugal and gravity terms :math:`h + g` at ``(q, v)`` [N, N m]."""
        if self._nle is None:
            self._restore()
            self._nle = self.data.nle.copy()
        return self._nle

    def tree_matrix(self) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio's mass matrix of the last pass (upper triangle) and its diagonal, as views.

        For the physics step (:class:`flexarm.python_step.DirectStep`), which
        overwrites it with its step matrix for Pinocchio's tree factorisation:
        the state is updated next; read before that, its terms come from the
        pass run again.
        """
        self._stale = True
        return self._tree_M, self._tree_M_diag

    def _restore(self) -> None:
        """Run :meth:`update`'s pass again if the data does not hold it: the step overwrote
        its mass matrix (a step that failed), or the physics step left its partial pass
        (:meth:`set_stepped`)."""
        if self._stale:
            pin.computeAllTerms(self.model, self.data, self.q, self.v)
            self._stale = False

    @property
    def bias_object(self) -> np.ndarray:
        """:math:`\\dot J_{bi}\\dot q` of the two object frames, ``(2, 6)`` [m/s^2, rad/s^2].

        Read from the pass of :meth:`update` on first use (the physics step does not need it).
        """
        if not self._bias_valid:
            self._restore()
            model, data, b = self.model, self.data, self._bias
            for i, of in enumerate(self._object_frames):
                b[i] = pin.getFrameClassicalAcceleration(model, data, of, _LWA).vector
            self._bias_valid = True
        return self._bias

    def _hand_terms(self):
        if self._hand is None:
            self._restore()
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

    def relative_jacobian(self) -> np.ndarray:
        """:math:`A = J_{b1} - J_{b2}`, the grasp's six rows (eqs. 17-18), ``(6, nv)`` (a new array)."""
        J1, J2 = self.object_jacobians
        return J1 - J2

    def closure_error(self) -> np.ndarray:
        """Grasp closure error :math:`c(q)` over all six directions.

        .. math::

            c = \\begin{bmatrix} p_{b1} - p_{b2} \\\\ \\log(R_{b1} R_{b2}^T) \\end{bmatrix}

        [m, rad]; its time derivative is :math:`(J_{b1} - J_{b2})\\dot q` near closure.
        """
        if self._closure is None:
            self._closure = closure_of(*self.transform_object_to_world)
        return self._closure

    def spring_force(self) -> np.ndarray:
        """Generalised spring and structural damping force [N]."""
        return self.system.fmodel.spring_force(self.q, self.v)

    def energy(self) -> float:
        """Total energy: kinetic + gravity + spring [J] (object included)."""
        kinetic = 0.5 * float(self.v @ self.M @ self.v)
        gravity = float(pin.computePotentialEnergy(self.model, self.data, self.q))
        return kinetic + gravity + self.system.fmodel.spring_energy(self.q)


def closure_of(transform_b1_to_world: pin.SE3, transform_b2_to_world: pin.SE3) -> np.ndarray:
    """Grasp closure error of two object-frame placements (:meth:`SystemState.closure_error`).

    .. math::

        c = \\begin{bmatrix} p_{b1} - p_{b2} \\\\ \\log(R_{b1} R_{b2}^T) \\end{bmatrix}

    Returns:
        ``(6,)`` [m, rad].
    """
    T1, T2 = transform_b1_to_world, transform_b2_to_world
    return np.concatenate(
        (T1.translation - T2.translation, pin.log3(T1.rotation.dot(T2.rotation.T)))
    )


def step_pass(model: pin.Model, data: pin.Data, q, v, object_frames) -> tuple:
    """The pass the physics step reads at ``(q, v)``, and the object frames' terms of it.

    Pinocchio's ``crba`` in the world convention (it writes the joints' placements
    and Jacobians, and the mass matrix's upper triangle, as ``computeAllTerms``
    does) and ``nonLinearEffects`` (:math:`h + g` in ``data.nle``); no more.

    Args:
        model, data: The system's model and a data of it (written).
        q: Configuration ``(nq,)`` [rad, m] (unchecked).
        v: Velocity ``(nv,)`` [rad/s, m/s] (unchecked).
        object_frames: The two object frames' indices.

    Returns:
        :func:`object_frame_terms` of the pass (a plain tuple: made once a step).
    """
    pin.crba(model, data, q, _WORLD)
    pin.nonLinearEffects(model, data, q, v)
    return object_frame_terms(model, data, object_frames)


def object_frame_terms(model: pin.Model, data: pin.Data, object_frames) -> tuple:
    """The object frames' Jacobians and placements of the pass last run on ``data``.

    Args:
        model, data: The system's model and a data holding a pass's joint placements
            and Jacobians (``computeAllTerms`` or :func:`step_pass`).
        object_frames: The two object frames' indices.

    Returns:
        ``(J_b1, J_b2, T_b1, T_b2)``: the Jacobians, world-aligned at the frame,
        ``(6, nv)`` (each call returns a new array, a copy of the pass's, so they are
        kept as they are), and the placements (``pin.SE3``, ``data.oMf``'s).
    """
    of1, of2 = object_frames
    return (
        pin.getFrameJacobian(model, data, of1, _LWA),
        pin.getFrameJacobian(model, data, of2, _LWA),
        pin.updateFramePlacement(model, data, of1),
        pin.updateFramePlacement(model, data, of2),
    )
