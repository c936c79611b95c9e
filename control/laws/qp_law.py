"""The symmetric hybrid law with the joint limits inside: one ProxSuite QP per sample.

:class:`QPHybridController` computes, at each sample, the pseudo-inverse
hybrid law's command :math:`c` (eqs. 27-29 with its options, posture task
included: :class:`~flexarm.control.laws.hybrid.SymmetricHybridController`) and then
the joint command :math:`\\dot\\theta_c = x` closest to it in the metric of the
task,

.. math::

    \\min_x\\; \\tfrac12 (x - c)^T H (x - c), \\qquad
    H = J_{D\\theta}^T J_{D\\theta} + w\\,\\sigma_1^2\\,P, \\qquad
    l \\le x \\le u

with :math:`P = I - J^{+}J` the projector on the null space of
:math:`J_{D\\theta}` (the SVD truncated to the controller's rank) and
:math:`w` ``posture_weight`` (relative to :math:`\\sigma_1^2`, the largest
squared singular value): the task velocity :math:`J x` is kept first, the
null-space posture task at the lower weight. Expanded, the objective is
:math:`\\tfrac12\\|J x - (S K_{zp} e_z + J\\dot\\theta_h)\\|^2 + \\tfrac w2
\\|P(x - \\dot\\theta_h - \\dot\\theta_n)\\|^2` up to a constant: the hybrid
law's task velocity and posture rate. :math:`H` is positive definite, and
when no bound is active the minimiser is :math:`x = c`, the pseudo-inverse
law's command (to the QP tolerance).

The bounds are a list of limit objects (``limits``,
:mod:`flexarm.control.laws.limits`): by default the URDF's velocity limits and its
position limits as a velocity bound over the next sample; an effort bound when
asked (:func:`~flexarm.control.laws.limits.default_limits`, a ``[qp]`` table).
Their margins and gains (``velocity_margin``, ``position_margin``,
``position_gain``, ``effort_limits``) are the limits' arguments, not the law's.

*Decisions.* Where limits conflict the earlier one wins (velocity, then position,
then effort): the box is made consistent before the solve, so the QP is always
feasible, and an infeasible task never breaks a bound; the task velocity error
:math:`\\|J(x - c)\\|` grows instead, and :meth:`log` reports it per sample with
the active bounds. The terms' integrals (``K_zi``) are held while a bound is
active (:attr:`~flexarm.control.laws.terms.Term.hold`). The feed-forward terms
are evaluated at the QP's command, the motion being :math:`x - \\dot\\theta_h`;
the inertia feed-forward accelerates toward the QP's own predicted next command
(:mod:`flexarm.control.laws.qp_prediction`), not the plan's.

Build, then solve: :meth:`QPHybridController.build` returns the sample's
:class:`LimitQP` (``H``, ``g``, bounds and where each comes from);
:meth:`QPHybridController.solve` solves it with one dense ProxSuite QP, created
once and updated each sample, warm-started from the previous solution.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexarm.control.laws.box_qp import WarmBoxQP
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.laws.interface import ControlSample, JointLimits, LawOutput, trusted_output
from flexarm.control.laws.limits import (
    BOUND_KINDS,
    UNBOUNDED_RATE,
    EffortLimit,
    LimitList,
    LimitSetup,
    PositionLimit,
    VelocityLimit,
    default_limits,
)
from flexarm.control.laws.qp_prediction import CommandPredictor
from flexarm.control.laws.retiming import PlanRetimer
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive

__all__ = [
    "BOUND_KINDS",
    "LOG_COLUMNS",
    "UNBOUNDED_RATE",
    "LimitQP",
    "LimitSolution",
    "QPHybridController",
]

#: Columns of :meth:`QPHybridController.log`.
_LOG_NAMES = (
    "task_rate_error",
    "active_bounds",
    "qp_iterations",
    "qp_solved",
    "pose_error",
    "command_change",
    "qp_accuracy",
    "plan_rate",
)
LOG_COLUMNS = _LOG_NAMES


class LimitQP(NamedTuple):
    """The QP of one sample (see the module docstring).

    Attributes:
        H: Hessian ``(n, n)``.
        g: Linear term :math:`-Hc` ``(n,)``.
        lower: :math:`l` ``(n,)`` [rad/s].
        upper: :math:`u` ``(n,)`` [rad/s].
        lower_kind: Index in the law's :attr:`~QPHybridController.bound_kinds`
            (:data:`BOUND_KINDS` first) of each lower bound's source.
        upper_kind: The same for the upper bounds.
        unconstrained: :math:`c`, the pseudo-inverse law's command [rad/s].
        task_jacobian: :math:`J_{D\\theta}` of the sample.
        lambda_min: A lower bound of the smallest eigenvalue of ``H``.
    """

    H: np.ndarray
    g: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    lower_kind: np.ndarray
    upper_kind: np.ndarray
    unconstrained: np.ndarray
    task_jacobian: np.ndarray
    lambda_min: float


class LimitSolution(NamedTuple):
    """The solved QP of one sample.

    Attributes:
        x: The joint command :math:`\\dot\\theta_c` [rad/s].
        active: Joints at a bound (box multiplier non-zero) ``(n,)`` bool.
        task_rate_error: :math:`\\|J(x - c)\\|`, the task velocity given up
            [m/s and rad/s mixed, the task's own metric].
        iterations: ProxSuite iterations.
        solved: Whether ProxSuite reached its tolerance (else ``x`` is ``c``
            clipped into the box).
    """

    x: np.ndarray
    active: np.ndarray
    task_rate_error: float
    iterations: int
    solved: bool


class QPHybridController(SymmetricHybridController):
    """The hybrid law with the URDF joint limits as QP bounds (module docstring).

    Args:
        *args: As :class:`~flexarm.control.laws.hybrid.SymmetricHybridController`.
        limits: The :class:`~flexarm.control.laws.limits.Limit` objects, earlier
            ones winning; ``None``: :func:`~flexarm.control.laws.limits.default_limits`
            (velocity, then position).
        posture_weight: :math:`w`, the null-space weight relative to :math:`\\sigma_1^2` [-].
        internal_weight: Weight of the internal (relative) task rows against the
            absolute ones [-]: at a bound, the object's pose gives way, not the grasp.
        always_solve: Solve the QP at every sample; by default a sample whose
            pseudo-inverse command lies strictly inside the box takes it as the
            solution (it is the QP's exact minimiser) without calling ProxSuite.
        eps_abs: ProxSuite's absolute tolerance.
        retime: Re-time the plan ahead of the velocity limits
            (:mod:`flexarm.control.laws.retiming`; needs the run's plan, which the
            scenario loop gives through :meth:`plan`).
        **kwargs: As :class:`~flexarm.control.laws.hybrid.SymmetricHybridController`.
    """

    name = "qp"

    def __init__(
        self,
        *args,
        limits=None,
        posture_weight: float = 1e-2,
        internal_weight: float = 100.0,
        always_solve: bool = False,
        eps_abs: float = 1e-10,
        retime: bool = False,
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        if not isinstance(retime, bool | np.bool_):
            raise InvalidInputError("retime", retime, "True or False")
        self.retimer = (
            PlanRetimer(self.system, self.selection, self.control_period) if retime else None
        )
        self.internal_weight = check_positive("internal_weight", internal_weight)
        self._row_weights = np.r_[np.ones(6), np.full(6, self.internal_weight)]
        self.always_solve = bool(always_solve)
        self.posture_weight = check_positive("posture_weight", posture_weight)
        self.eps_abs = check_positive("eps_abs", eps_abs)
        self._joint_limits = JointLimits.from_system(self.system)
        limits = default_limits() if limits is None else limits
        self.limits = LimitList(limits, self._limit_setup())
        self._qp = WarmBoxQP(self.servo_gain.size, self.eps_abs)
        self._last_qp: LimitQP | None = None
        self._last = None
        self.last_solution: LimitSolution | None = None
        self.predictor = CommandPredictor(self)
        self._rows: list = []

    @classmethod
    def from_experiment(cls, system, servo_gain, experiment, law: str = "paper", **options):
        """The QP law with an :class:`~flexarm.control.scenario.run.Experiment`'s gains and options."""
        return experiment.controller(system, servo_gain, law, cls=cls, **options)

    def reset(self) -> None:
        super().reset()
        self._rows = []
        self._qp.reset()
        self.predictor.reset()
        if self.retimer is not None:
            self.retimer.reset()

    def plan(self, trajectory) -> None:
        """The run's planned object trajectory (re-timed with ``retime``; else unused)."""
        if self.retimer is not None:
            self.retimer.start(trajectory)

    @property
    def needs_state(self) -> bool:
        """The hybrid law's, and the re-timing's look-ahead from the sampled configuration."""
        return super().needs_state or self.retimer is not None

    def commanded_acceleration(self, sample, command, unconstrained, planned) -> np.ndarray:
        """:math:`(\\hat x_{k+1} - x_k)/T_s`, the QP's predicted change [rad/s^2].

        :mod:`flexarm.control.laws.qp_prediction`, with
        :math:`\\hat c_{k+1} = c_k + T_s\\ddot\\theta_d` (``planned``).
        """
        T = self.control_period
        predicted = self.predictor.predict(sample, command, unconstrained + T * planned)
        return (predicted - command) / T

    @property
    def last_qp(self) -> LimitQP | None:
        """The QP of the last sample (built on demand where its solve was skipped)."""
        if self._last_qp is None and self._last is not None:
            self._last_qp = self.build(*self._last)
        return self._last_qp

    # ----------------------------------------------------------------- limits
    def _limit_setup(self) -> LimitSetup:
        return LimitSetup(self._joint_limits, self.control_period, self.servo_gain)

    @property
    def joint_limits(self) -> JointLimits:
        """The URDF limits the limits are set up from (setting it sets them up again)."""
        return self._joint_limits

    @joint_limits.setter
    def joint_limits(self, value: JointLimits) -> None:
        if not isinstance(value, JointLimits):
            raise InvalidInputError("joint_limits", value, "a JointLimits")
        self._joint_limits = value
        self.limits.setup(self._limit_setup())

    @property
    def bound_kinds(self) -> tuple[str, ...]:
        """Names of the bound kinds :class:`LimitQP` records (:data:`BOUND_KINDS` first)."""
        return self.limits.kinds

    # The limits' parameters, read back (None without such a limit).
    velocity_margin = property(lambda self: _read(self, VelocityLimit, "margin"), doc="m_v [-]")
    position_margin = property(lambda self: _read(self, PositionLimit, "margin"), doc="m_p [rad]")
    position_gain = property(lambda self: _read(self, PositionLimit, "gain"), doc="k_p [-]")
    effort_limits = property(lambda self: self.limits.find(EffortLimit) is not None)

    # ------------------------------------------------------------------ build
    def bounds(self, theta, theta_dot, sample_torque=None) -> tuple:
        """``(lower, upper, lower_kind, upper_kind)`` at joint angles [rad], rates [rad/s].

        The limits' box (:mod:`flexarm.control.laws.limits`); ``sample_torque``
        :math:`g_\\theta` [N m] (or ``None``) is for the effort bound.
        """
        return self.limits.bounds(theta, theta_dot, sample_torque)

    def _limit_torque(self, sample: ControlSample):
        """The sample torque a limit reads: as the loop applied it, else the law's at the state."""
        pre = sample.sample_torque
        if pre is None and self.limits.uses_sample_torque and self.uses_sample_torque:
            if sample.state is not None:  # a sample built outside the loop
                pre = self.sample_torque(sample.state)
        return pre

    def box(self, sample: ControlSample) -> tuple:
        """:meth:`bounds` of a sample (with :math:`g_\\theta` for the effort bound)."""
        return self.bounds(sample.theta, sample.theta_dot, self._limit_torque(sample))

    def inside_box(self, sample: ControlSample, command) -> bool:
        """Whether ``command`` [rad/s] lies strictly inside :meth:`box` (no box formed)."""
        return self.limits.inside(
            sample.theta, sample.theta_dot, self._limit_torque(sample), command
        )

    def build(self, sample: ControlSample, unconstrained, box=None) -> LimitQP:
        """The QP of a sample around the pseudo-inverse command :math:`c` [rad/s] (its box if known)."""
        J = sample.task_jacobian
        _, s, Vt = (
            np.linalg.svd(J, full_matrices=False) if sample.task_svd is None else sample.task_svd
        )
        r = self.rank
        Vr = Vt[:r]
        n = J.shape[1]
        w = self.posture_weight * s[0] * s[0]
        WJ = self._row_weights[:, None] * J
        H = WJ.T @ WJ + w * (np.eye(n) - Vr.T @ Vr)
        H = np.ascontiguousarray(0.5 * (H + H.T))
        c = np.asarray(unconstrained, dtype=float)
        lo, hi, lo_kind, hi_kind = self.box(sample) if box is None else box
        lo, hi = np.ascontiguousarray(lo), np.ascontiguousarray(hi)
        lam = min(float(s[r - 1] * s[r - 1]), w) if r < n else float(s[r - 1] * s[r - 1])
        return LimitQP(H, -(H @ c), lo, hi, lo_kind, hi_kind, c, J, lam)

    # ------------------------------------------------------------------ solve
    def solve(self, problem: LimitQP) -> LimitSolution:
        """Solve ``problem`` (warm-started from the previous sample)."""
        res = self._qp.solve(problem)
        solved = WarmBoxQP.solved(res)
        if solved:
            x = np.clip(np.array(res.x), problem.lower, problem.upper)
            z = np.array(res.z)[-x.size :]
            scale = max(1.0, float(np.max(np.abs(problem.g))))
            # A bound whose multiplier is below the solver's noise still acts if c lies
            # beyond it (a gentle position bound cut c by 3e-4 rad/s with |z| = 6e-5).
            c = problem.unconstrained
            beyond = (c < problem.lower) | (c > problem.upper)
            active = (np.abs(z) > 1e3 * self.eps_abs * scale) | beyond
        else:
            x = np.clip(problem.unconstrained, problem.lower, problem.upper)
            active = (x == problem.lower) | (x == problem.upper)
        err = float(np.linalg.norm(problem.task_jacobian @ (x - problem.unconstrained)))
        return LimitSolution(x, active, err, int(res.info.iter), bool(solved))

    def accuracy(self, problem: LimitQP) -> float:
        """Bound on :math:`\\max|x - x^*|` [rad/s] from ProxSuite's tolerance.

        A dual residual :math:`\\|Hx + g + z\\|_\\infty \\le \\epsilon` gives, with no
        active bound, :math:`\\|x - c\\|_2 \\le \\sqrt n\\,\\epsilon/\\lambda_{min}(H)`,
        with :math:`\\lambda_{min}(H) \\ge \\min(\\sigma_r^2, w\\sigma_1^2)` (row weights >= 1).
        """
        return float(np.sqrt(problem.H.shape[0]) * self.eps_abs / problem.lambda_min)

    # ------------------------------------------------------------------ law
    @trusted_output
    def command(self, sample: ControlSample) -> LawOutput:
        """The pseudo-inverse law's command, then the QP (module docstring)."""
        rate = 1.0
        if self.retimer is not None and self.retimer.trajectory is not None and sample.k >= 0:
            rate = self.retimer.rate  # r_k, the plan rate of this sample
            sample = self.retimer.retimed(sample, self.limits.velocity_bound, self._pinv)
        # The pseudo-inverse law's output (kept as last_output), its feed-forward not yet.
        out = self.law_output(sample, feedforward=False)
        c = out.velocity_command
        sol, accuracy, n_active, change = self._solution(sample, c)
        self.last_solution = sol
        self.terms.set_hold(n_active > 0)
        ff = None
        if self.terms.has_feedforward:
            ff = self.feedforward(sample, sol.x, c, sol.x - out.force_part)
        if sample.k >= 0:  # not while settling before t = 0 (flexarm.control.scenario.rest)
            e = self.selection * out.z_error
            pose_error = math.sqrt(e.dot(e))  # np.linalg.norm's own sqrt(x . x) of a vector
            self._rows.append(
                (sol.task_rate_error, n_active, sol.iterations, sol.solved, pose_error, change,
                 accuracy, rate)
            )  # fmt: skip
        return LawOutput(sol.x, ff)

    def _solution(self, sample: ControlSample, c) -> tuple:
        """``(solution, accuracy [rad/s], active bounds, max |x - c| [rad/s])`` at ``c`` [rad/s]."""
        self._last = (sample, c, None)
        if not self.always_solve and self.inside_box(sample, c):
            # c is feasible and the unconstrained minimiser: the QP's exact solution
            # (then x - c = 0: no bound active, command_change 0).
            self._last_qp = None
            return LimitSolution(c, np.zeros(c.size, bool), 0.0, 0, True), 0.0, 0, 0.0
        self._last_qp = self.build(sample, c)
        sol = self.solve(self._last_qp)
        change = float(np.abs(sol.x - c).max())
        return sol, self.accuracy(self._last_qp), int(sol.active.sum()), change

    def log(self) -> dict:
        """Per-sample record of the run (:data:`LOG_COLUMNS`).

        ``task_rate_error`` (:attr:`LimitSolution.task_rate_error`), ``active_bounds``
        (count), ``qp_iterations``, ``qp_solved``, ``pose_error``
        (:math:`\\|S e_z\\|` at the sample [m and rad mixed]), ``command_change``
        (:math:`\\max|x - c|` [rad/s]), ``qp_accuracy`` (:meth:`accuracy`) and
        ``plan_rate`` (the re-timed plan's rate :math:`r` [-], 1 without ``retime``).
        """
        names = _LOG_NAMES
        cols = list(zip(*self._rows, strict=True)) if self._rows else [()] * len(names)
        return {name: np.array(col) for name, col in zip(names, cols, strict=True)}


def _read(law: QPHybridController, cls, name: str):
    """Attribute ``name`` of the law's first limit of class ``cls`` (``None`` without one)."""
    limit = law.limits.find(cls)
    return None if limit is None else getattr(limit, name)
