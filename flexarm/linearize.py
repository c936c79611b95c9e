"""Linear models of the closed chain with the velocity servo (paper eqs. 31-33).

Substituting the servo of eq. (24), :math:`\\tau = \\Lambda(\\dot\\theta_c - L^T\\dot q)`,
into eq. (21) gives the closed-chain dynamics of eq. (31). flexarm linearises them
about an *operating point*: a posture on the constraint manifold held at rest
(:math:`\\dot q = 0`, :math:`\\ddot q = 0`) under gravity, with an internal force
:math:`f_{r0}` and the servo command :math:`\\dot\\theta_{c0} = \\Lambda^{-1}\\tau_0`
that produces the holding torques :math:`\\tau_0`. With :math:`\\delta q` the
tangent displacement (``q = pin.integrate(q0, dq)``), the linear equations are

.. math::

    M\\,\\delta\\ddot q + A^T\\delta f_r = -K_\\ell\\,\\delta q - D\\,\\delta\\dot q
    + L\\Lambda\\,\\delta\\dot\\theta_c + w, \\qquad A\\,\\delta\\ddot q = 0,

    K_\\ell = K + \\frac{\\partial g}{\\partial q} + \\frac{\\partial (A^T f_{r0})}{\\partial q},
    \\qquad D = C + L(\\Lambda + D_f) L^T

and, eliminating :math:`\\delta f_r` as in eq. (23), the continuous pair of eq. (32),
state :math:`x = [\\delta\\dot q;\\; \\delta q]`,

.. math::

    \\dot x = \\begin{bmatrix} -M^{-1}\\eta D & -M^{-1}\\eta K_\\ell \\\\ I & 0 \\end{bmatrix} x
    + \\begin{bmatrix} M^{-1}\\eta L\\Lambda \\\\ 0 \\end{bmatrix}\\delta\\dot\\theta_c
    + \\begin{bmatrix} M^{-1}\\eta \\\\ 0 \\end{bmatrix} w .

:math:`w` is a generalised force [N, N m]; the paper's input :math:`(g + h)` of
eq. (32) is :math:`-w`. A joint torque :math:`\\tau` added to the servo's (gravity
compensation, a feed-forward) is :math:`w = L\\tau`; its sensor outputs are
:attr:`Linearization.hand_torque` and :attr:`Linearization.f_r_torque`.
:math:`D_f = c + F_c/v_b` is the slope at rest of the URDF joint friction
:math:`-c\\dot\\theta - F_c\\tanh(\\dot\\theta/v_b)` (:mod:`flexarm.joint_dynamics`; 0 without
one): exact for the viscous part, valid only for :math:`|\\dot\\theta| \\ll v_b` for
the Coulomb part. The paper's term :math:`A^T(AM^{-1}A^T)^{-1}\\dot A\\dot q`
and the Coriolis terms are quadratic in :math:`\\dot q` and vanish from a
linearisation at rest; the paper's :math:`-M^{-1}\\eta K q` becomes
:math:`-M^{-1}\\eta K_\\ell\\delta q` with the geometric terms of gravity and of
the internal force.

**Minimal form.** Because :math:`q` is redundant, the pair above has spurious
zero eigenvalues (:math:`A\\delta q` and :math:`A\\delta\\dot q` are free double
integrators). With :math:`N` an orthonormal basis of the null space of
:math:`A(q_0)`, :math:`\\delta q = N\\xi`:

.. math::

    N^T M N\\,\\ddot\\xi + N^T D N\\,\\dot\\xi + N^T K_\\ell N\\,\\xi =
    N^T L\\Lambda\\,\\delta\\dot\\theta_c + N^T w

(exact at an equilibrium: the curvature of the manifold enters only through
:math:`\\partial(A^Tf_{r0})/\\partial q`).

**Which derivatives are analytic.** :math:`M`, :math:`A`, :math:`\\eta` are exact;
:math:`\\partial g/\\partial q` is Pinocchio's analytic
``computeGeneralizedGravityDerivatives``; :math:`K`, :math:`C`, :math:`L\\Lambda`
are exact. :math:`\\partial(A^T f_{r0})/\\partial q` (the constraint rows are
world-aligned Jacobians at moving points, for which Pinocchio has no derivative
of :math:`J^T f` with :math:`f` fixed in the world) is a central finite
difference on the manifold (``pin.integrate``, step ``fd_step``). The wrist-sensor
outputs (hand wrenches) are central finite differences of
:func:`flexarm.dynamics.forward_dynamics`. Internal forces are linear outputs
of the same KKT elimination (eq. 22).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .cooperative import CooperativeSystem
from .dynamics import forward_dynamics, projected_dynamics
from .exceptions import InvalidInputError, SingularityError
from .input_checks import check_positive
from .kkt import KKTSolver
from .operating_point import OperatingPoint, check_operating_point, rest_operating_point
from .state import SystemState

__all__ = [
    "LinearModel",
    "Linearization",
    "MinimalCoordinates",
    "OperatingPoint",
    "linearize",
    "minimal_coordinates",
    "rest_operating_point",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Relative singular-value threshold for the rank of A.
RANK_RTOL = 1e-8


class MinimalCoordinates(NamedTuple):
    """Null-space basis of :math:`A(q)`: :math:`\\delta q = N\\xi`.

    Attributes:
        basis: :math:`N`, orthonormal columns, ``(nv, nv - rank)``.
        rank: Rank of :math:`A(q)`.
        generic_rank: Rank of :math:`A` at a generic posture of the system.
    """

    basis: np.ndarray
    rank: int
    generic_rank: int


class LinearModel(NamedTuple):
    """A linear second-order model :math:`\\dot x = A x + B u + E w`, :math:`x = [\\dot y; y]`.

    ``y`` is :math:`\\delta q` (redundant form, ``basis = I``) or :math:`\\xi`
    (minimal form), with :math:`\\delta q = N y`.

    Attributes:
        A: State matrix ``(2n, 2n)``.
        B: Input matrix for :math:`\\delta\\dot\\theta_c` ``(2n, n_theta)`` [rad/s].
        E: Input matrix for a generalised force ``(2n, nv)`` [N, N m].
        M: Mass matrix ``(n, n)``.
        D: Damping matrix (structural + servo) ``(n, n)``.
        K: Linearised stiffness :math:`K_\\ell` ``(n, n)``.
        basis: ``(nv, n)``, maps ``y`` to :math:`\\delta q`.
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    M: np.ndarray
    D: np.ndarray
    K: np.ndarray
    basis: np.ndarray

    @property
    def n(self) -> int:
        """Number of (redundant or minimal) coordinates."""
        return self.M.shape[0]

    def tangent(self, x) -> tuple[np.ndarray, np.ndarray]:
        """:math:`(\\delta q, \\delta\\dot q)` of a state ``x = [ydot; y]``."""
        n = self.n
        return self.basis @ x[n:], self.basis @ x[:n]


class Linearization(NamedTuple):
    """The closed chain linearised at an operating point (see the module docstring).

    Attributes:
        point: The operating point.
        full: Redundant form (eq. 32), state :math:`[\\delta\\dot q; \\delta q]`.
        minimal: Minimal form, state :math:`[\\dot\\xi; \\xi]`.
        coordinates: The null-space basis used.
        f_r_state, f_r_input: :math:`\\delta f_r = F_x x + F_u\\delta\\dot\\theta_c`
            (redundant state), selected rows, world-aligned [N, N m].
        hand_wrenches: Wrenches of the hands on the object at the operating point,
            world-aligned at the hand frames, ``(2, 6)`` [N, N m].
        hand_state, hand_input: :math:`\\delta f_h = H_x x + H_u\\delta\\dot\\theta_c`,
            ``(12, 2 nv)`` and ``(12, n_theta)`` (rows: hand 1 then hand 2).
    """

    point: OperatingPoint
    full: LinearModel
    minimal: LinearModel
    coordinates: MinimalCoordinates
    f_r_state: np.ndarray
    f_r_input: np.ndarray
    hand_wrenches: np.ndarray
    hand_state: np.ndarray
    hand_input: np.ndarray

    @property
    def hand_torque(self) -> np.ndarray:
        """:math:`H_\\tau = \\partial f_h/\\partial\\tau` ``(12, n_theta)``: a joint torque's wrist wrenches.

        A joint torque :math:`\\tau` [N m] is the generalised force :math:`w = L\\tau`;
        the command enters the same solve only as :math:`\\tau = \\Lambda\\,\\delta\\dot\\theta_c`
        (eq. 24), so :math:`H_\\tau = H_u\\Lambda^{-1}` (the wrenches are affine in
        :math:`\\tau`: no truncation error, rounding only).
        """
        return self.hand_input / self.point.servo_gain

    @property
    def f_r_torque(self) -> np.ndarray:
        """:math:`\\partial f_r/\\partial\\tau = F_u\\Lambda^{-1}`, selected rows, world-aligned (eq. 22)."""
        return self.f_r_input / self.point.servo_gain

    def minimal_outputs(self) -> tuple[np.ndarray, np.ndarray]:
        """``(H_x N2, H_u)``: hand-wrench output matrices for the minimal state."""
        N = self.coordinates.basis
        n = N.shape[1]
        nv = N.shape[0]
        T = np.zeros((2 * nv, 2 * n))
        T[:nv, :n] = N
        T[nv:, n:] = N
        return self.hand_state @ T, self.hand_input


# ---------------------------------------------------------------- coordinates
def _rank(A: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    if A.shape[0] == 0:
        return 0, np.zeros(0), np.eye(A.shape[1])
    _, s, Vt = np.linalg.svd(A)
    r = int(np.sum(s > RANK_RTOL * max(s[0], 1.0)))
    return r, s, Vt


def _object_jacobians(system: CooperativeSystem, data: pin.Data, q) -> np.ndarray:
    model = system.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return np.array([pin.getFrameJacobian(model, data, a.object_frame, _LWA) for a in system.arms])


def _constraint_matrix(system: CooperativeSystem, data, q) -> np.ndarray:
    J = _object_jacobians(system, data, q)
    return (J[0] - J[1])[system.constrained_idx]


def _generic_rank(system: CooperativeSystem) -> int:
    rng = np.random.default_rng(0)
    dv = np.zeros(system.nv)
    dv[system.fmodel.theta_idx_v] = rng.uniform(-0.1, 0.1, system.fmodel.n_theta)
    q = pin.integrate(system.model, system.q0, dv)
    return _rank(_constraint_matrix(system, system.model.createData(), q))[0]


def minimal_coordinates(system: CooperativeSystem, q) -> MinimalCoordinates:
    """An orthonormal basis of the null space of :math:`A(q)` (the independent coordinates).

    Args:
        system: The cooperative system.
        q: Configuration [rad, m].

    Raises:
        SingularityError: the rank of :math:`A(q)` differs from its rank at a
            generic posture (the minimal coordinates change dimension there).
    """
    q = system.fmodel.check_q(q)
    A = _constraint_matrix(system, system.model.createData(), q)
    r, s, Vt = _rank(A)
    generic = _generic_rank(system)
    if r != generic:
        raise SingularityError(
            f"the grasp constraint A(q) has rank {r} at this posture but {generic} at a "
            f"generic one (singular values {np.array2string(s, precision=3)}): minimal "
            "coordinates do not exist here"
        )
    return MinimalCoordinates(Vt[r:].T.copy(), r, generic)


# ---------------------------------------------------------------- operating point
def linearize(
    system: CooperativeSystem,
    point: OperatingPoint,
    fd_step: float = 1e-6,
    closure_tol: float = 1e-9,
    rest_tol: float = 1e-6,
) -> Linearization:
    """Linearise the closed chain with the velocity servo at ``point`` (eqs. 31-32).

    Args:
        system: Any cooperative system.
        point: A rest operating point (e.g. from :func:`rest_operating_point`).
        fd_step: Central finite-difference step on the manifold [rad, m].
        closure_tol: Largest accepted closure error of ``point.q`` [m, rad].
        rest_tol: Largest accepted :math:`|\\ddot q|` at the point [m/s^2, rad/s^2].

    Raises:
        InvalidInputError: ``point`` is off the constraint manifold (the message gives
            the closure error) or not at rest.
        SingularityError: the minimal coordinates do not exist at ``point.q``.
    """
    if not isinstance(system, CooperativeSystem):
        raise InvalidInputError("system", system, "a CooperativeSystem")
    h = check_positive("fd_step", fd_step)
    point = check_operating_point(system, point, check_positive("closure_tol", closure_tol))
    fm, nv = system.fmodel, system.nv
    q0, gain = point.q, point.servo_gain
    coords = minimal_coordinates(system, q0)
    state = SystemState(system, q0)
    solver = KKTSolver()
    fd0 = forward_dynamics(state, point.joint_torques, solver)
    if np.max(np.abs(fd0.ddq)) > rest_tol:
        raise InvalidInputError(
            "point",
            "OperatingPoint",
            f"a rest state (|ddq| <= {rest_tol:g})",
            f"|ddq| = {np.max(np.abs(fd0.ddq)):.3e}: not an equilibrium with its command",
        )
    pd = projected_dynamics(state)
    M, M_inv, A, Lc = pd.M, pd.M_inv, pd.A, pd.constraint_inertia
    L_gain = fm.L * gain
    K_l = _stiffness(system, point, h)
    D = fm.C + L_gain @ fm.L.T
    if fm.joint_dynamics is not None:  # the URDF joint friction's slope at rest
        slope = fm.joint_dynamics.linearization(np.zeros(fm.n_theta)).slope
        D = D + (fm.L * slope) @ fm.L.T
    P = M_inv @ pd.eta
    full = _second_order(M, D, K_l, P @ L_gain, P, np.eye(nv))
    # Internal force (eq. 22): f_r = Lc (A M^-1 r1) with r1 = -K dq - D dv + L Lambda du.
    G = Lc @ A @ M_inv
    f_r_state = np.hstack([-G @ D, -G @ K_l])
    f_r_input = G @ L_gain
    N = coords.basis
    minimal = _second_order(N.T @ M @ N, N.T @ D @ N, N.T @ K_l @ N, N.T @ L_gain, N.T, N)
    H_x, H_u = _hand_wrench_jacobians(system, state, point, solver, h)
    return Linearization(
        point, full, minimal, coords, f_r_state, f_r_input, fd0.f_h.copy(), H_x, H_u
    )


def _stiffness(system: CooperativeSystem, point: OperatingPoint, h: float) -> np.ndarray:
    """:math:`K_\\ell = K + \\partial g/\\partial q + \\partial(A^T f_{r0})/\\partial q` (central differences, step ``h``)."""
    model, nv, q0 = system.model, system.nv, point.q
    data = model.createData()
    dg = pin.computeGeneralizedGravityDerivatives(model, data, q0)
    dG = np.empty((nv, nv))
    for j in range(nv):
        dq = np.zeros(nv)
        dq[j] = h
        Ap = _constraint_matrix(system, data, pin.integrate(model, q0, dq))
        Am = _constraint_matrix(system, data, pin.integrate(model, q0, -dq))
        dG[:, j] = (Ap - Am).T @ point.f_r / (2 * h)
    return system.fmodel.K + dg + dG


def _second_order(M, D, K, B_force, E_force, basis) -> LinearModel:
    """:math:`\\dot x = A x + B u + E w` from :math:`M\\ddot y = -D\\dot y - K y + \\ldots`.

    ``B_force`` and ``E_force`` map the inputs to accelerations (redundant form,
    already multiplied by :math:`M^{-1}\\eta`) or to generalised forces (minimal form,
    multiplied here by :math:`M^{-1}`).
    """
    n = M.shape[0]
    if basis.shape[0] == basis.shape[1] and np.array_equal(basis, np.eye(n)):
        # Redundant form: B_force = M^-1 eta L Lambda, E_force = M^-1 eta = P.
        P = E_force
        Avv, Avq, Bv, Ev = -P @ D, -P @ K, B_force, E_force
    else:
        Minv = np.linalg.inv(M)
        Avv, Avq, Bv, Ev = -Minv @ D, -Minv @ K, Minv @ B_force, Minv @ E_force
    Amat = np.block([[Avv, Avq], [np.eye(n), np.zeros((n, n))]])
    Bmat = np.vstack([Bv, np.zeros((n, Bv.shape[1]))])
    Emat = np.vstack([Ev, np.zeros((n, Ev.shape[1]))])
    return LinearModel(Amat, Bmat, Emat, M, D, K, basis)


def _hand_wrench_jacobians(system, state, point, solver, h):
    """Central differences of the wrist-sensor wrenches of forward_dynamics."""
    fm = system.fmodel
    model, nv, th = system.model, system.nv, fm.theta_idx_v
    q0, gain, u0 = point.q, point.servo_gain, point.velocity_command

    def wrenches(dq, dv, du):
        state.update(pin.integrate(model, q0, dq), dv, check=False)
        tau = gain * (u0 + du - dv[th])
        return forward_dynamics(state, tau, solver, check=False).f_h.reshape(12)

    z_v, z_u = np.zeros(nv), np.zeros(fm.n_theta)
    H_x = np.empty((12, 2 * nv))
    H_u = np.empty((12, fm.n_theta))
    for j in range(nv):
        e = np.zeros(nv)
        e[j] = h
        H_x[:, j] = (wrenches(z_v, e, z_u) - wrenches(z_v, -e, z_u)) / (2 * h)
        H_x[:, nv + j] = (wrenches(e, z_v, z_u) - wrenches(-e, z_v, z_u)) / (2 * h)
    for j in range(fm.n_theta):
        e = np.zeros(fm.n_theta)
        e[j] = h
        H_u[:, j] = (wrenches(z_v, z_v, e) - wrenches(z_v, z_v, -e)) / (2 * h)
    state.update(q0, z_v, check=False)
    return H_x, H_u
