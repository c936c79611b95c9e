"""Closed-chain statics with the joints held (the rest state of the pair).

With the joint angles :math:`\\theta` held, the deflections and the internal
force at rest satisfy the deflection rows of eq. (21) and the loop closure,

.. math::

    K(e - e_0) + g_e(q) + A_e^T f_r = 0, \\qquad c(q) = 0,

solved by Newton iterations on :math:`(e, f_r)` with the Jacobian
:math:`[[K_{ee}, A_e^T], [A_e, 0]]` (minimum-norm steps, since :math:`A` may be
rank-deficient).

The answer depends on the system and its inputs only: it is computed once per
system and input (:func:`flexarm.system_cache.system_memo`), every run's start.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .constraint import grasp_constraint
from .cooperative import CooperativeSystem
from .exceptions import ConvergenceError
from .state import SystemState
from .system_cache import dynamics_key, system_memo

__all__ = ["ClosedChainEquilibrium", "closed_chain_equilibrium"]


class ClosedChainEquilibrium(NamedTuple):
    """Result of :func:`closed_chain_equilibrium`.

    Attributes:
        q: Equilibrium configuration.
        f_r: Internal force of the selected directions (world-aligned) [N, N m].
        joint_torques: Torques that hold the joints, :math:`g_\\theta + A_\\theta^T f_r` [N m].
        iterations: Newton iterations.
    """

    q: np.ndarray
    f_r: np.ndarray
    joint_torques: np.ndarray
    iterations: int


def closed_chain_equilibrium(
    system: CooperativeSystem, q=None, tol: float = 1e-11, max_iter: int = 50
) -> ClosedChainEquilibrium:
    """Gravity equilibrium of the closed chain with the joints held at ``q``.

    Args:
        system: The cooperative system.
        q: Configuration whose joint angles are held (default ``system.q0``).
        tol: Tolerance on the residual [N] and closure [m].
        max_iter: Newton iteration limit.

    Raises:
        ConvergenceError: no convergence.
        InvalidInputError: a ``q`` of the wrong size or not finite.
    """
    q = system.q0 if q is None else system.fmodel.check_q(q)
    tol, max_iter = float(tol), int(max_iter)
    key = ("closed_chain_equilibrium", q.tobytes(), tol, max_iter, *dynamics_key(system))
    held = system_memo(system, key, lambda: _frozen(_equilibrium(system, q, tol, max_iter)))
    return held._replace(
        q=held.q.copy(), f_r=held.f_r.copy(), joint_torques=held.joint_torques.copy()
    )


def _frozen(eq: ClosedChainEquilibrium) -> ClosedChainEquilibrium:
    """``eq`` with read-only arrays (the memo's copy)."""
    for arr in (eq.q, eq.f_r, eq.joint_torques):
        arr.flags.writeable = False
    return eq


def _equilibrium(system, q, tol: float, max_iter: int) -> ClosedChainEquilibrium:
    """The Newton iterations of :func:`closed_chain_equilibrium` from ``q`` (checked)."""
    fm = system.fmodel
    state = SystemState(system, q)
    e_v, th = fm.e_idx_v, fm.theta_idx_v
    n_e = e_v.size
    lam = np.zeros(system.n_constraints)
    q = state.q.copy()
    zeros = np.zeros(fm.nv)
    for it in range(1, max_iter + 1):
        con = grasp_constraint(state)
        A_e = con.A[:, e_v]
        r1 = -fm.spring_force(q, zeros)[e_v] + state.nle[e_v] + A_e.T @ lam
        r2 = con.error
        if max(np.max(np.abs(r1)), np.max(np.abs(r2), initial=0.0)) < tol:
            tau = state.nle[th] + con.A[:, th].T @ lam
            return ClosedChainEquilibrium(q, lam, tau, it)
        m = lam.size
        Jac = np.block([[fm.K_ee, A_e.T], [A_e, np.zeros((m, m))]])
        step = np.linalg.lstsq(Jac, -np.concatenate([r1, r2]), rcond=1e-12)[0]
        dq = np.zeros(fm.nv)
        dq[e_v] = step[:n_e]
        q = pin.integrate(system.model, q, dq)
        lam = lam + step[n_e:]
        state.update(q, zeros, check=False)
    raise ConvergenceError(f"closed-chain statics did not converge in {max_iter} iterations")
