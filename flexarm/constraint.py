"""The closed-chain grasp constraint (paper eqs. 15-19).

With both object frames :math:`\\Sigma_{b1}, \\Sigma_{b2}` expressed
world-aligned at their origins, the rigid grasp requires
:math:`J_{b1}\\dot q_1 = J_{b2}\\dot q_2` (eq. 15), i.e.

.. math::

    A(q)\\,\\dot q = 0, \\qquad A = [J_{b1}\\;\\; -J_{b2}] \\quad (17, 18)

and at acceleration level :math:`A\\ddot q + \\dot A\\dot q = 0` (eq. 19). The paper
orders the columns as :math:`[\\theta; e]`; flexarm keeps Pinocchio's ``v``
order and gives the index sets instead (``FlexibleModel.theta_idx_v`` and
``e_idx_v``). Only the rows of the directions selected by
``CooperativeSystem.constrained`` are kept (e.g. ``("x", "y", "rz")`` for a
planar grasp).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .state import SystemState

__all__ = ["GraspConstraint", "grasp_constraint"]


class GraspConstraint(NamedTuple):
    """The constraint rows at one state.

    Attributes:
        A: Constraint matrix, ``(m, nv)``.
        drift: :math:`\\dot A\\dot q`, ``(m,)`` [m/s^2, rad/s^2].
        error: Closure error :math:`c(q)` of the selected directions [m, rad].
        velocity_error: :math:`A\\dot q` [m/s, rad/s].
    """

    A: np.ndarray
    drift: np.ndarray
    error: np.ndarray
    velocity_error: np.ndarray


def grasp_constraint(state: SystemState) -> GraspConstraint:
    """Constraint matrix, drift term and closure error of the grasp (eqs. 17-19)."""
    sel = state.system.constrained_idx
    A = state.relative_jacobian()
    drift = state.bias_object[0] - state.bias_object[1]
    error = state.closure_error()
    if sel.size != 6:
        A, drift, error = A[sel], drift[sel], error[sel]
    return GraspConstraint(A, drift, error, A @ state.v)
