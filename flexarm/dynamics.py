"""Closed-chain forward dynamics and the projected form (paper eqs. 20-23).

The dynamics of the two arms and the object (eq. 21),

.. math::

    L\\tau = M\\ddot q + h + Kq + g + A^T f_r, \\qquad A\\ddot q + \\dot A\\dot q = 0,

are solved as one KKT system (:mod:`flexarm.kkt`) for :math:`\\ddot q` and the
internal force :math:`f_r` (world-aligned at the object frame). Pinocchio's
``computeAllTerms`` supplies :math:`M` and :math:`h + g` (which include the two
object halves, see :mod:`flexarm.cooperative`); flexarm adds the springs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .constraint import grasp_constraint
from .exceptions import InvalidInputError
from .input_checks import as_finite_vector
from .kkt import KKTSolution, KKTSolver, KKTSystem
from .state import SystemState
from .workspace import stick_to_hand, virtual_sticks

__all__ = [
    "ForwardDynamics",
    "ProjectedDynamics",
    "build_forward_dynamics_kkt",
    "forward_dynamics",
    "generalized_force",
    "hand_wrenches",
    "projected_dynamics",
]


class ForwardDynamics(NamedTuple):
    """Result of :func:`forward_dynamics` (all wrenches world-aligned).

    Attributes:
        ddq: Generalised accelerations :math:`\\ddot q` [rad/s^2, m/s^2].
        f_r: Internal force/moment on the object, eq. (5), at the object
            frame, ``(6,)`` [N, N m]; zero in unconstrained or dependent directions.
        f_a: Net external wrench on the object, :math:`f_{b1} + f_{b2}` [N, N m]
            (``None`` if not requested, as for the following two).
        f_b: Wrench each hand exerts on the object, at :math:`O_{bi}`, ``(2, 6)``.
        f_h: The same wrenches at the hand frames (the wrist sensors), ``(2, 6)``.
        residual: :math:`\\|A\\ddot q + \\dot A\\dot q\\|_\\infty` [m/s^2, rad/s^2].
            With Baumgarte gains it still measures eq. (19), so it then holds the
            stabilisation term by design.
        rank: Numerical rank of :math:`A`.
        kkt: The solver's raw solution.
    """

    ddq: np.ndarray
    f_r: np.ndarray
    f_a: np.ndarray
    f_b: np.ndarray
    f_h: np.ndarray
    residual: float
    rank: int
    kkt: KKTSolution


def generalized_force(state: SystemState, tau, damping: bool = True, check: bool = True):
    """:math:`L(\\tau + \\tau_f) - K(e - e_0) - C\\dot e - (h + g)` for joint torques ``tau`` [N m].

    :math:`\\tau_f` is the URDF joint friction of :mod:`flexarm.joint_dynamics`
    (when the model has any).

    Args:
        state: The state.
        tau: Joint torques ``(n_theta,)`` [N m].
        damping: Include the structural damping :math:`C\\dot e`.
        check: Validate ``tau`` (shape, finiteness).
    """
    fm = state.system.fmodel
    if check:
        tau = as_finite_vector("tau", tau, fm.n_theta)
    e_v = fm.e_idx_v
    f = -state.nle
    f[e_v] += fm.elastic_force(state.q[fm.e_idx_q] - fm.e_rest, state.v[e_v] if damping else None)
    f[fm.theta_idx_v] += tau
    if fm.joint_dynamics is not None:  # URDF joint damping and friction (joint_dynamics.py)
        f[fm.theta_idx_v] += fm.joint_dynamics.torque(state.v[fm.theta_idx_v])
    return f


def build_forward_dynamics_kkt(
    state: SystemState,
    tau,
    damping: bool = True,
    baumgarte: tuple[float, float] = (0.0, 0.0),
    check: bool = True,
) -> KKTSystem:
    """The KKT system of eqs. (21)-(19) at ``state``.

    Args:
        state: The current state.
        tau: Joint torques, ``(n_theta,)`` [N m].
        damping: Include the structural damping of the springs.
        baumgarte: Gains :math:`(\\alpha, \\beta)` [1/s, 1/s^2] of the stabilised
            constraint :math:`A\\ddot q = -\\dot A\\dot q - \\alpha A\\dot q - \\beta c`.
    """
    alpha, beta = baumgarte
    if alpha or beta:
        con = grasp_constraint(state)
        A = con.A
        b = -con.drift - alpha * con.velocity_error - beta * con.error
    else:
        sel = state.system.constrained_idx
        A = state.relative_jacobian()
        b = state.bias_object[1] - state.bias_object[0]
        if sel.size != 6:
            A, b = A[sel], b[sel]
    return KKTSystem(state.M, -generalized_force(state, tau, damping, check), A, b)


def hand_wrenches(state: SystemState, accelerations, f_r_full) -> tuple:
    """Wrenches the hands exert on the object, from the object halves' motion.

    Hand *i* carries half of the object; the wrench it applies at :math:`O_{bi}`
    is that half's Newton-Euler wrench plus :math:`\\pm f_r` (eq. 4):

    .. math::

        f_{bi} = \\tfrac12\\left[m(a_i - g_0);\\; I_w\\dot\\omega_i +
        \\omega_i\\times I_w\\omega_i\\right] \\pm f_r

    Args:
        state: The state.
        accelerations: Classical accelerations of the two object frames, ``(2, 6)``.
        f_r_full: Internal force ``(6,)`` (world-aligned).

    Returns:
        ``(f_b, f_h, f_a)``: ``(2, 6)``, ``(2, 6)`` and ``(6,)`` [N, N m].
    """
    obj = state.system.object
    m_half = 0.5 * obj.mass
    I_half = 0.5 * obj.inertia
    g0 = state.model.gravity.linear
    twists = state.object_twists()
    sticks = virtual_sticks(state)
    f_b = np.empty((2, 6))
    f_h = np.empty((2, 6))
    for i, sign in enumerate((1.0, -1.0)):
        R = state.transform_object_to_world[i].rotation
        Iw = R @ I_half @ R.T
        w = twists[i, 3:]
        f_b[i, :3] = m_half * (accelerations[i, :3] - g0) + sign * f_r_full[:3]
        f_b[i, 3:] = Iw @ accelerations[i, 3:] + pin.skew(w) @ (Iw @ w) + sign * f_r_full[3:]
        f_h[i] = stick_to_hand(f_b[i], sticks[i])
    return f_b, f_h, f_b[0] + f_b[1]


def forward_dynamics(
    state: SystemState,
    tau,
    solver: KKTSolver | None = None,
    damping: bool = True,
    baumgarte: tuple[float, float] = (0.0, 0.0),
    wrenches: bool = True,
    check: bool = True,
) -> ForwardDynamics:
    """Accelerations and object forces of the closed chain (eqs. 20-22).

    Args:
        state: The current state (already updated).
        tau: Joint torques ``(n_theta,)`` [N m], in ``FlexibleModel.theta_idx_v`` order.
        solver: A :class:`KKTSolver` to reuse (warm start); a new one if ``None``.
        damping: Include structural damping.
        baumgarte: Constraint stabilisation gains (see :func:`build_forward_dynamics_kkt`).
        wrenches: Compute the object wrenches ``f_a``, ``f_b``, ``f_h`` (else ``None``).
        check: Validate ``state``, ``solver`` and ``tau``.

    Raises:
        InvalidInputError: ``state`` not a :class:`~flexarm.state.SystemState`,
            ``solver`` not a :class:`~flexarm.kkt.KKTSolver`, a bad ``tau``.
    """
    if check:
        _check_state(state, solver)
    solver = KKTSolver() if solver is None else solver
    kkt = build_forward_dynamics_kkt(state, tau, damping, baumgarte, check)
    sol = solver.solve(kkt, check=False)
    sel = state.system.constrained_idx
    f_r = np.zeros(6)
    f_r[sel] = sol.multiplier
    if wrenches:
        acc = state.J_object @ sol.x + state.bias_object
        f_b, f_h, f_a = hand_wrenches(state, acc, f_r)
    else:
        f_b = f_h = f_a = None
    if baumgarte == (0.0, 0.0):
        residual = sol.primal_residual
    else:
        residual = float(np.max(np.abs(kkt.A @ sol.x + grasp_drift(state)))) if sel.size else 0.0
    return ForwardDynamics(sol.x, f_r, f_a, f_b, f_h, residual, sol.rank, sol)


def _check_state(state, solver) -> None:
    if not isinstance(state, SystemState):
        raise InvalidInputError("state", state, "a SystemState (flexarm.state) of the system")
    if solver is not None and not isinstance(solver, KKTSolver):
        raise InvalidInputError("solver", solver, "a KKTSolver (flexarm.kkt) or None")


def grasp_drift(state: SystemState) -> np.ndarray:
    """:math:`\\dot A\\dot q` of the selected directions."""
    sel = state.system.constrained_idx
    return (state.bias_object[0] - state.bias_object[1])[sel]


class ProjectedDynamics(NamedTuple):
    """The closed-chain dynamics with :math:`f_r` eliminated (eq. 23).

    .. math::

        \\eta\\,(L\\tau - h - Kq - g) = M\\ddot q + A^T \\Lambda_c \\dot A\\dot q,
        \\qquad \\eta = I - A^T \\Lambda_c A M^{-1},
        \\qquad \\Lambda_c = (A M^{-1} A^T)^{+}

    The pseudo-inverse replaces the paper's inverse, which does not exist when
    :math:`A` has dependent rows.

    Attributes:
        eta: :math:`\\eta`, ``(nv, nv)``.
        constraint_inertia: :math:`\\Lambda_c`, ``(m, m)``.
        M: Mass matrix.
        M_inv: Its inverse.
        A: Constraint matrix.
        drift: :math:`\\dot A\\dot q`.
    """

    eta: np.ndarray
    constraint_inertia: np.ndarray
    M: np.ndarray
    M_inv: np.ndarray
    A: np.ndarray
    drift: np.ndarray

    @property
    def constrained_mass_matrix(self) -> np.ndarray:
        """:math:`\\eta M = M - A^T\\Lambda_c A`, symmetric positive semi-definite.

        It equals :math:`M` on admissible velocities (:math:`A\\dot q = 0`) and
        vanishes on the constrained directions :math:`M^{-1}A^T`; it is the mass
        matrix of the closed chain in joint space, for linear models and modes.
        """
        return self.M - self.A.T @ self.constraint_inertia @ self.A

    def acceleration(self, generalized_force) -> np.ndarray:
        """:math:`\\ddot q = M^{-1}(\\eta f - A^T\\Lambda_c\\dot A\\dot q)`."""
        rhs = self.eta @ generalized_force - self.A.T @ (self.constraint_inertia @ self.drift)
        return self.M_inv @ rhs

    def internal_force(self, generalized_force) -> np.ndarray:
        """Eq. (22): :math:`f_r = \\Lambda_c(\\dot A\\dot q + A M^{-1} f)` (selected rows)."""
        return self.constraint_inertia @ (self.drift + self.A @ (self.M_inv @ generalized_force))


def projected_dynamics(state: SystemState, rcond: float = 1e-10) -> ProjectedDynamics:
    """:math:`\\eta` and :math:`\\Lambda_c` of eq. (23) at ``state``."""
    con = grasp_constraint(state)
    M_inv = np.linalg.inv(state.M)
    G = con.A @ M_inv @ con.A.T
    Lc = np.linalg.pinv(G, rcond=rcond, hermitian=True)
    eta = np.eye(state.system.nv) - con.A.T @ Lc @ con.A @ M_inv
    return ProjectedDynamics(eta, Lc, state.M, M_inv, con.A, con.drift)
