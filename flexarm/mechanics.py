"""Single-arm mechanics with the joints held: statics and natural frequencies."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg

from .exceptions import ConvergenceError, InvalidInputError
from .input_checks import as_finite_vector
from .model import FlexibleModel

__all__ = ["LockedModes", "StaticEquilibrium", "locked_joint_modes", "static_equilibrium"]


class StaticEquilibrium(NamedTuple):
    """Result of :func:`static_equilibrium`.

    Attributes:
        q: Equilibrium configuration (joint angles as given, deflections solved).
        deflections: The deflection vector :math:`e` [m].
        joint_torques: Torques the joints must exert to hold it [N m].
        iterations: Fixed-point iterations used.
    """

    q: np.ndarray
    deflections: np.ndarray
    joint_torques: np.ndarray
    iterations: int


class LockedModes(NamedTuple):
    """Natural modes of the deflections with the joints locked.

    Attributes:
        frequencies: Natural frequencies, ascending [Hz].
        shapes: Mode shapes, one column per mode, mass-normalised, in the order
            of ``FlexibleModel.e_idx_v`` [m].
    """

    frequencies: np.ndarray
    shapes: np.ndarray


def static_equilibrium(
    fmodel: FlexibleModel,
    q,
    frame: str | None = None,
    wrench=None,
    gravity: bool = True,
    tol: float = 1e-13,
    max_iter: int = 100,
) -> StaticEquilibrium:
    """Deflections of an arm held at its joint angles, under gravity and a wrench.

    With the joints held, the deflection rows of eq. (8) at rest read

    .. math::

        K (e - e_0) = J_e^T(q)\\, w - g_e(q),

    solved by fixed-point iteration because :math:`J_e` and :math:`g_e` depend
    on the deflected geometry. The joint rows give the holding torques
    :math:`\\tau = g_\\theta(q) - J_\\theta^T w`.

    Args:
        fmodel: The flexible arm.
        q: Configuration whose joint angles are held [rad]; its deflections are
            the starting guess [m].
        frame: Frame where ``wrench`` acts (e.g. the grasp frame).
        wrench: Wrench applied *to the arm* at ``frame``, ``[f; n]`` in the
            world-aligned frame at the frame origin [N, N m].
        gravity: Include gravity.
        tol: Convergence tolerance on the deflection update [m].
        max_iter: Iteration limit.

    Raises:
        InvalidInputError: bad ``q``, ``frame`` or ``wrench``.
        ConvergenceError: no convergence (load close to buckling or too large).
    """
    model = fmodel.model
    q = fmodel.check_q(q).copy()
    if (frame is None) != (wrench is None):
        raise InvalidInputError("wrench", wrench, "given together with frame")
    fid = fmodel.frame_id(frame) if frame is not None else None
    w = as_finite_vector("wrench", wrench, 6) if wrench is not None else None
    if fmodel.n_e == 0:
        raise InvalidInputError("fmodel", "rigid model", "a model with at least one spring")
    data, e_idx, gen = model.createData(), fmodel.e_idx_v, np.zeros(model.nv)
    k_ee, K_ee = np.diag(fmodel.K)[e_idx], (fmodel.K_ee if fmodel.coupled else None)
    for it in range(1, max_iter + 1):
        _held_load(model, data, q, gravity, fid, w, gen)
        if K_ee is None:
            e_new = fmodel.e_rest - gen[e_idx] / k_ee
        else:
            e_new = fmodel.e_rest - np.linalg.solve(K_ee, gen[e_idx])
        step = np.max(np.abs(e_new - q[fmodel.e_idx_q]))
        q[fmodel.e_idx_q] = e_new
        if not np.all(np.isfinite(e_new)):
            break
        if step < tol:
            return StaticEquilibrium(q, e_new - fmodel.e_rest, gen[fmodel.theta_idx_v], it)
    raise ConvergenceError(f"static equilibrium did not converge in {max_iter} iterations")


def _held_load(model, data, q, gravity: bool, fid, w, out: np.ndarray) -> None:
    """``out[:] =`` :math:`g(q) - J^T(q)\\,w`, the load the held arm's springs carry [N, N m]."""
    out[:] = pin.computeGeneralizedGravity(model, data, q) if gravity else 0.0
    if w is not None:
        pin.computeJointJacobians(model, data, q)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        out -= J.T @ w


def locked_joint_modes(fmodel: FlexibleModel, q) -> LockedModes:
    """Natural frequencies with the joints locked.

    Solves the generalised eigenproblem of the deflection blocks of the mass and
    stiffness matrices,

    .. math::

        K_{ee}\\,\\phi = \\omega^2 M_{ee}(q)\\,\\phi, \\qquad f = \\omega / 2\\pi.

    Args:
        fmodel: The flexible arm.
        q: Configuration [rad, m].
    """
    q = fmodel.check_q(q)
    if fmodel.n_e == 0:
        raise InvalidInputError("fmodel", "rigid model", "a model with at least one spring")
    model = fmodel.model
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    e = fmodel.e_idx_v
    w2, phi = scipy.linalg.eigh(fmodel.K[np.ix_(e, e)], M[np.ix_(e, e)])
    return LockedModes(np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), phi)
