"""Grasp solver: a configuration in which both hands hold the object.

Given the object's pose and its grasp points, :func:`solve_grasp` moves the
actuated joints from a guess until every hand frame coincides with its target
(deflections stay at rest). It is an inverse-kinematics problem on the
configuration manifold, solved by a Levenberg-Marquardt iteration whose steps
are box-constrained QPs (ProxSuite):

.. math::

    \\min_{\\delta}\\ \\tfrac12\\lVert J\\delta + r\\rVert^2 + \\tfrac{\\lambda}2\\lVert\\delta\\rVert^2
    \\quad\\text{s.t.}\\quad q_{lo} - q \\le \\delta \\le q_{hi} - q,
    \\qquad q \\leftarrow q \\oplus \\delta \\ (\\texttt{pin.integrate})

with, for each hand :math:`i`, the residual
:math:`r_i = \\log_6\\big(({}^0T^{*}_{hi})^{-1}\\,{}^0T_{hi}(q)\\big)` and
:math:`J_i = J_{\\log_6}(r_i)\\,{}^{hi}J_{hi}(q)` (local frame), restricted to the
active joints. Because the step lives in the tangent space and the update is
``pin.integrate``, continuous joints (``nq = 2``) and any ``nq != nv`` joint work.
The limits bound only one-coordinate joints with finite limits
(:func:`flexarm.joints.bounded_joints`). :math:`\\lambda` adapts (accepted steps
shrink it, rejected steps raise it), and tends to zero near the solution, so the
last iterations are Gauss-Newton steps that close the grasp to round-off.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ._proxsuite import proxsuite
from .exceptions import GraspError, InvalidInputError
from .frames import frame_id
from .input_checks import check_positive
from .joints import bounded_joints, check_configuration

__all__ = ["GraspSolution", "hand_errors", "solve_grasp"]


@dataclass(frozen=True, eq=False)
class GraspSolution:
    """Result of :func:`solve_grasp`.

    Attributes:
        q: The configuration [rad, m] (a read-only array).
        position_error: Largest distance between a hand and its target [m].
        rotation_error: Largest angle between a hand and its target [rad].
        iterations: Accepted Levenberg-Marquardt steps (0: the guess closed already).
    """

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int

    def __post_init__(self):
        q = np.array(self.q, dtype=float)
        q.flags.writeable = False
        object.__setattr__(self, "q", q)


def hand_errors(model: pin.Model, data, frames: Sequence[int], targets, q) -> np.ndarray:
    """``(n_hands, 2)``: distance [m] and angle [rad] of each hand from its target."""
    pin.framesForwardKinematics(model, data, q)
    out = np.empty((len(frames), 2))
    for k, (f, target) in enumerate(zip(frames, targets, strict=True)):
        err = target.inverse() * data.oMf[f]
        out[k] = (np.linalg.norm(err.translation), np.linalg.norm(pin.log3(err.rotation)))
    return out


def _residual(model, data, frames, targets, q, active):
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    r, J = [], []
    for f, target in zip(frames, targets, strict=True):
        err = target.actInv(data.oMf[f])
        rk = pin.log6(err).vector
        Jf = pin.getFrameJacobian(model, data, f, pin.ReferenceFrame.LOCAL)
        r.append(rk)
        J.append(pin.Jlog6(err) @ Jf[:, active])
    return np.concatenate(r), np.vstack(J)


def solve_grasp(
    model: pin.Model,
    hand_frames: Sequence[str | int],
    targets: Sequence[pin.SE3],
    q_guess,
    active_idx_v: Sequence[int] | None = None,
    tol: float = 1e-10,
    max_iter: int = 300,
    hand_names: Sequence[str] | None = None,
) -> GraspSolution:
    """Joint configuration that puts each hand frame at its target pose.

    Args:
        model: The Pinocchio model holding the arms (e.g.
            ``FlexibleModel.from_urdf(combine_urdfs(...)).model``).
        hand_frames: Frame names or ids of the hands.
        targets: ``transform_grasp_to_world`` of each hand's grasp point.
        q_guess: Starting configuration [rad, m]; within the joint limits.
        active_idx_v: Velocity indices the solver may move (default all; pass
            ``fmodel.theta_idx_v`` to keep the deflections at their guess).
        tol: Required distance [m] and angle [rad] of every hand.
        max_iter: Iteration limit.
        hand_names: Names of the hands for the error message (default
            ``"hand 1"``, ``"hand 2"``, ...).

    Returns:
        The frozen :class:`GraspSolution`.

    Raises:
        GraspError: no configuration within the limits reaches; the message
            names the hand that misses most and its remaining error [m], [rad].
        InvalidInputError: bad frame, target, guess (including a guess outside
            the joint limits or unnormalised continuous-joint coordinates).
    """
    frames = [f if isinstance(f, int) else frame_id(model, f, "hand_frames") for f in hand_frames]
    targets = list(targets)
    if len(targets) != len(frames) or not all(isinstance(t, pin.SE3) for t in targets):
        raise InvalidInputError("targets", targets, f"{len(frames)} pinocchio.SE3 poses")
    q = check_configuration(model, q_guess, "q_guess").copy()
    tol = check_positive("tol", tol)
    names = list(hand_names or [f"hand {k + 1}" for k in range(len(frames))])
    active = np.arange(model.nv) if active_idx_v is None else np.asarray(active_idx_v, int)
    if active.size == 0 or active.min() < 0 or active.max() >= model.nv:
        raise InvalidInputError("active_idx_v", active, f"indices in [0, {model.nv})")
    problem = _GraspProblem(model, model.createData(), frames, targets, active)
    errs = problem.errors(q)
    if errs.max() <= tol:
        return GraspSolution(q, float(errs[:, 0].max()), float(errs[:, 1].max()), 0)
    q, it, errs = _levenberg_marquardt(problem, _StepBox(model, active), q, tol, max_iter)
    if errs.max() <= tol:
        return GraspSolution(q, float(errs[:, 0].max()), float(errs[:, 1].max()), it)
    worst = int(np.argmax(errs[:, 0] + errs[:, 1]))
    raise GraspError(
        f"{names[worst]} cannot reach its grasp point within the joint limits: the best "
        f"configuration found leaves it {errs[worst, 0]:.3e} m and {errs[worst, 1]:.3e} rad "
        f"away (tolerance {tol:g})",
        float(errs[:, 0].max()),
        float(errs[:, 1].max()),
    )


class _GraspProblem(NamedTuple):
    """The hands, their targets and the joints that may move (residuals of :func:`solve_grasp`)."""

    model: pin.Model
    data: object
    frames: list
    targets: list
    active: np.ndarray

    def errors(self, q) -> np.ndarray:
        """:func:`hand_errors` at ``q``."""
        return hand_errors(self.model, self.data, self.frames, self.targets, q)

    def residual(self, q):
        """``(r, J)``: the stacked ``log6`` residual and its Jacobian in the active joints."""
        return _residual(self.model, self.data, self.frames, self.targets, q, self.active)


class _StepBox:
    """The Levenberg-Marquardt step within the joint limits: a ProxSuite box QP.

    .. math::

        \\min_s \\tfrac12 s^T H s + g^T s, \\qquad
        \\theta_{min} - \\theta \\le s_b \\le \\theta_{max} - \\theta

    on the active joints with finite limits (:func:`flexarm.joints.bounded_joints`);
    without any, the plain solve :math:`s = -H^{-1}g`.
    """

    def __init__(self, model: pin.Model, active: np.ndarray):
        self.iq, iv, self.lo, self.hi = bounded_joints(model, active)
        col = {int(v): k for k, v in enumerate(active)}
        cols = np.array([col[int(v)] for v in iv], dtype=int)
        self.C = np.zeros((cols.size, active.size))
        self.C[np.arange(cols.size), cols] = 1.0
        self.qp = proxsuite.proxqp.dense.QP(active.size, 0, cols.size)
        self.qp.settings.eps_abs = 1e-13
        self.qp.settings.verbose = False

    def step(self, H: np.ndarray, g: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The step of the active joints from ``q`` [rad, m]."""
        if not self.iq.size:
            return np.linalg.solve(H, -g)
        q_b = q[self.iq]
        self.qp.init(H, g, None, None, self.C, self.lo - q_b, self.hi - q_b)
        self.qp.solve()
        step = np.array(self.qp.results.x)
        return step if np.all(np.isfinite(step)) else np.linalg.solve(H, -g)

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` with the QP's tolerance-level overshoot of a bound removed."""
        if self.iq.size:
            q[self.iq] = np.clip(q[self.iq], self.lo, self.hi)
        return q


def _levenberg_marquardt(problem: _GraspProblem, box: _StepBox, q, tol: float, max_iter: int):
    """Damped Gauss-Newton on the manifold from ``q``; ``(q, accepted steps, hand errors)``.

    Stops at the first accepted step with every hand within ``tol``, after
    ``max_iter`` trials, or when the damping exceeds 1e8.
    """
    model, active = problem.model, problem.active
    r, J = problem.residual(q)
    cost = 0.5 * float(r @ r)
    lam = 1e-3 * max(cost, 1e-12)
    it = 0
    eye = np.eye(active.size)
    for _ in range(max_iter):
        step = box.step(J.T @ J + lam * eye, J.T @ r, q)
        dv = np.zeros(model.nv)
        dv[active] = step
        q_new = box.clip(pin.integrate(model, q, dv))
        r_new, J_new = problem.residual(q_new)
        cost_new = 0.5 * float(r_new @ r_new)
        if cost_new < cost:
            q, r, J, cost = q_new, r_new, J_new, cost_new
            lam = max(lam / 10.0, 1e-14 * max(cost, 1e-30))
            it += 1
            errs = problem.errors(q)
            if errs.max() <= tol:
                return q, it, errs
        else:
            lam *= 10.0
            if lam > 1e8:
                break
    return q, it, problem.errors(q)
