"""Rest operating points of the closed chain with the velocity servo (eqs. 31-32).

An operating point is a posture on the constraint manifold held at rest
(:math:`\\dot q = 0`, :math:`\\ddot q = 0`) under gravity, with an internal
force :math:`f_{r0}` and the servo command
:math:`\\dot\\theta_{c0} = \\Lambda^{-1}\\tau_0` that produces the holding
torques :math:`\\tau_0`. :func:`rest_operating_point` finds one;
:func:`flexarm.linearize.linearize` linearises about it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg

from .constraint import grasp_constraint
from .cooperative import CooperativeSystem
from .exceptions import ConvergenceError, InvalidInputError
from .input_checks import as_finite_vector
from .state import SystemState
from .statics import closed_chain_equilibrium

__all__ = ["OperatingPoint", "check_operating_point", "rest_operating_point"]


class OperatingPoint(NamedTuple):
    """A rest state of the closed chain with the servo (v = 0, ddq = 0).

    Attributes:
        q: Configuration on the constraint manifold [rad, m].
        velocity_command: :math:`\\dot\\theta_{c0} = \\Lambda^{-1}\\tau_0` [rad/s].
        joint_torques: Holding torques :math:`\\tau_0` [N m].
        f_r: Internal force (multiplier, world-aligned, selected directions) [N, N m].
        servo_gain: :math:`\\Lambda` [N m s/rad].
    """

    q: np.ndarray
    velocity_command: np.ndarray
    joint_torques: np.ndarray
    f_r: np.ndarray
    servo_gain: np.ndarray


def _servo_gain(system, servo_gain) -> np.ndarray:
    gain = as_finite_vector("servo_gain", servo_gain, system.fmodel.n_theta)
    if np.any(gain <= 0):
        raise InvalidInputError("servo_gain", gain, "positive gains [N m s/rad]")
    return gain


def _rest_residual(system, state: SystemState, f_r) -> np.ndarray:
    fm = system.fmodel
    con = grasp_constraint(state)
    r_e = (state.nle - fm.spring_force(state.q, np.zeros(fm.nv)) + con.A.T @ f_r)[fm.e_idx_v]
    return np.concatenate([r_e, con.error])


def rest_operating_point(
    system: CooperativeSystem,
    servo_gain,
    q=None,
    internal_force=None,
    tol: float = 1e-11,
    max_iter: int = 50,
    fd_step: float = 1e-7,
) -> OperatingPoint:
    """A rest posture under gravity, optionally with a prescribed internal force.

    Without ``internal_force``: the joint angles of ``q`` are held and the
    deflections and internal force follow (:func:`~flexarm.statics.closed_chain_equilibrium`).
    With it: starting from that joint-held state, the joints are free too and a
    Newton iteration (finite-difference Jacobian) solves the deflection rows of
    eq. (21) at rest and the closure :math:`c(q) = 0` for :math:`(\\theta, e, f_r)`,
    with :math:`f_r` as close as the equilibrium allows to
    :math:`f_{r,d} = \\mathrm{diag}(R_a, R_a)\\,{}^af_{r,d}` (minimum-norm steps in the
    null space of the equilibrium equations). Components the joints cannot
    change at rest (e.g. the out-of-plane internal forces of a planar pair, which
    its statics fixes) keep their equilibrium values. Either way
    :math:`\\tau_0 = g_\\theta + A_\\theta^T f_r` and
    :math:`\\dot\\theta_{c0} = \\tau_0/\\Lambda` (eq. 24 at rest).

    Args:
        system: The cooperative system.
        servo_gain: :math:`\\Lambda` per joint [N m s/rad].
        q: Starting posture (default ``system.q0``) [rad, m].
        internal_force: Desired :math:`{}^af_r` in the object frame ``(6,)`` [N, N m];
            met in the directions the joints can squeeze (see above).
        tol: Tolerance on the residual [N] and closure [m].
        max_iter: Iteration limit.
        fd_step: Finite-difference step of the Jacobian [rad, m].

    Raises:
        ConvergenceError: no convergence.
    """
    fm = system.fmodel
    gain = _servo_gain(system, servo_gain)
    q = system.q0 if q is None else fm.check_q(q)
    if internal_force is None:
        eq = closed_chain_equilibrium(system, q, tol=tol, max_iter=max_iter)
        return OperatingPoint(eq.q, eq.joint_torques / gain, eq.joint_torques, eq.f_r, gain)
    f_obj = as_finite_vector("internal_force", internal_force, 6)
    q, f_r = _squeezed_rest(system, q, f_obj, tol, max_iter, fd_step)
    state = SystemState(system, q)
    con = grasp_constraint(state)
    tau0 = (state.nle + con.A.T @ f_r)[fm.theta_idx_v]
    return OperatingPoint(q.copy(), tau0 / gain, tau0, f_r, gain)


def _squeezed_rest(system, q, f_obj, tol: float, max_iter: int, fd_step: float):
    """The Newton iteration of :func:`rest_operating_point` with an internal force.

    From the joint-held statics at ``q``, joints and deflections free: the rest
    residual of eq. (21) and the closure driven to zero, :math:`f_r` as close to
    the desired ``f_obj`` (object frame) as the equilibrium allows.

    Returns:
        ``(q, f_r)`` at the rest [rad, m], [N, N m] (world-aligned, selected rows).
    """
    from .workspace import workspace_position

    fm = system.fmodel
    q = closed_chain_equilibrium(system, q, tol=tol, max_iter=max_iter).q
    state = SystemState(system, q)
    R_a = workspace_position(state).rotation_object_to_world
    f_d = np.concatenate([R_a @ f_obj[:3], R_a @ f_obj[3:]])[system.constrained_idx]
    f_r = closed_chain_equilibrium(system, q, tol=tol, max_iter=max_iter).f_r
    free = np.concatenate([fm.theta_idx_v, fm.e_idx_v])
    zeros = np.zeros(fm.nv)
    for _ in range(max_iter):
        state.update(q, zeros, check=False)
        r = _rest_residual(system, state, f_r)
        J = _rest_jacobian(system, state, q, f_r, free, fd_step)
        step = _rest_step(J, r, f_d - f_r, free.size)
        if np.max(np.abs(r)) < tol and np.max(np.abs(step[free.size :])) < tol:
            return q, f_r
        dq = np.zeros(fm.nv)
        dq[free] = step[: free.size]
        q = pin.integrate(system.model, q, dq)
        f_r = f_r + step[free.size :]
    raise ConvergenceError(
        f"rest operating point did not converge in {max_iter} iterations "
        f"(residual {np.max(np.abs(r)):.3e})"
    )


def _rest_jacobian(system, state, q, f_r, free, fd_step: float) -> np.ndarray:
    """The rest residual's Jacobian in ``(free coordinates, f_r)``: central differences in q.

    The ``f_r`` columns are exact (:math:`A_e^T` on the deflection rows); ``state``
    is left at a perturbed configuration (the caller updates it).
    """
    fm, model = system.fmodel, system.model
    zeros = np.zeros(fm.nv)
    r_size = fm.n_e + f_r.size
    J = np.zeros((r_size, free.size + f_r.size))
    J[: fm.n_e, free.size :] = grasp_constraint(state).A[:, fm.e_idx_v].T
    for j, idx in enumerate(free):
        dq = np.zeros(fm.nv)
        dq[idx] = fd_step
        state.update(pin.integrate(model, q, dq), zeros, check=False)
        rp = _rest_residual(system, state, f_r)
        state.update(pin.integrate(model, q, -dq), zeros, check=False)
        J[:, j] = (rp - _rest_residual(system, state, f_r)) / (2 * fd_step)
    return J


def _rest_step(J: np.ndarray, r: np.ndarray, f_gap: np.ndarray, n_f: int) -> np.ndarray:
    """A Newton step on the equilibrium; in its null space, the internal force toward its target.

    Args:
        J: The residual's Jacobian.
        r: The residual [N, m].
        f_gap: Desired minus current internal force [N, N m].
        n_f: Number of free coordinates (the step's first entries).
    """
    step = np.linalg.lstsq(J, -r, rcond=1e-12)[0]
    norms = np.linalg.norm(J, axis=0)  # the columns differ by 1e5: scale them
    scale = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    Z = scale[:, None] * scipy.linalg.null_space(J * scale, rcond=1e-10)
    if Z.shape[1]:
        w = np.linalg.lstsq(Z[n_f:], f_gap - step[n_f:], rcond=1e-10)[0]
        step = step + Z @ w
    return step


# ---------------------------------------------------------------- linearisation
def check_operating_point(system, point: OperatingPoint, tol: float) -> OperatingPoint:
    """``point`` validated for ``system``: on the constraint within ``tol`` [m, rad], at rest.

    Raises:
        InvalidInputError: naming ``point`` or the field of it that is wrong.
    """
    if not isinstance(point, OperatingPoint):
        raise InvalidInputError("point", point, "an OperatingPoint")
    fm = system.fmodel
    q = fm.check_q(point.q, "point.q")
    gain = _servo_gain(system, point.servo_gain)
    u0 = as_finite_vector("point.velocity_command", point.velocity_command, fm.n_theta)
    f_r = as_finite_vector("point.f_r", point.f_r, system.n_constraints)
    state = SystemState(system, q)
    err = float(np.max(np.abs(grasp_constraint(state).error), initial=0.0))
    if err > tol:
        raise InvalidInputError(
            "point.q",
            q,
            f"a configuration on the constraint manifold (closure error <= {tol:g})",
            f"closure error {err:.3e} m or rad",
        )
    return OperatingPoint(q, u0, gain * u0, f_r, gain)
