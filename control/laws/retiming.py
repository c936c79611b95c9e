"""Re-timing the planned motion ahead of the joint velocity limits (the QP law's ``retime``).

A velocity bound of the QP law (:mod:`flexarm.control.laws.qp_law`) stops a joint's
acceleration within one sample; the arms' joints then change speed abruptly,
and the closed chain feels it as a swing of the internal force (measured in
``docs/controllers.md``). :class:`PlanRetimer` instead slows the *plan*
before a joint gets there: the law follows the planned object trajectory
:math:`p(\\tau)` at a plan time :math:`\\tau` that advances at a rate
:math:`r \\in (0, 1]`,

.. math::

    \\tau_{k+1} = \\tau_k + T_s r_k, \\qquad
    z_d = p(\\tau_k), \\qquad \\dot z_d = r_k\\,\\dot p(\\tau_k),

with :math:`r` following :math:`r^*` through a critically damped second-order
filter of bandwidth :math:`\\omega` (``bandwidth``),
:math:`\\ddot r = \\omega^2(r^* - r) - 2\\omega\\dot r`, so that the joint
accelerations stay continuous. :math:`r^*` looks ahead: from the sampled
configuration the arms' joints are moved along the plan over ``horizon``
seconds in ``steps`` steps, :math:`q_{i+1} = q_i \\oplus h\\,J_{D\\theta}^{+}(q_i)
S\\dot p(\\tau_k + i h)` (deflections held), and

.. math::

    r^* = \\min\\Big(1,\\; \\min_{i, j} \\frac{f\\,\\bar v_j}{|J^{+}(q_i)S\\dot p(\\tau_k + ih)|_j}\\Big)

with :math:`\\bar v_j` the QP law's velocity bound of joint :math:`j` and
:math:`f` ``fraction``. The QP's bounds stay as the guarantee; with the plan
re-timed they are rarely the ones that act. Only the position part of the plan
is re-timed (the orientation is held, as the plan holds it).

*Decisions.* The look-ahead ignores the position limits (the QP's bounds
handle them) and stops where the predicted configuration is singular for the
law's inverse (it never raises: only the sampled configuration may). It is
kinematic (the current Jacobian at each
predicted configuration): predicting from the current Jacobian alone
underestimated the coming joint rates near the limit scenario's elbows and
re-timed too late (an internal-force swing of 0.24 N instead of 0.07 N).

*Cost.* The nodes' rates come from the Gram matrix of :math:`J` where the law's
inverse allows (:mod:`flexarm.control.laws.lookahead`: no SVD, the same rates to
rounding), and the predicted path is re-used: it is computed once every
``refresh`` samples (one look-ahead step of plan time, :math:`h / T_s`), one node
longer than the horizon, and each sample adds its own first node at the sampled
configuration; :math:`r^*` is the minimum over that node and the path's nodes
still ahead within the horizon. About 3.6 nodes per sample instead of 13
(``docs/controllers.md``: the cost and the swing, against the reference,
``lookahead = "svd"`` and ``refresh = 1``, the look-ahead of every node at every
sample through the law's ``pinv``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import ControlSample
from flexarm.control.laws.lookahead import LawInverse, PositionLookahead
from flexarm.control.laws.task_kinematics import TaskKinematics
from flexarm.exceptions import InvalidInputError, SingularityError
from flexarm.input_checks import check_positive

__all__ = ["PlanRetimer"]

#: Slowest plan rate [-]: the plan never stops (the QP's bounds hold the joints).
MIN_RATE = 0.05


class PlanRetimer:
    """:math:`\\tau`, :math:`r` and :math:`r^*` of the module docstring for one law.

    Args:
        system: The cooperative system.
        selection: Diagonal of :math:`S` ``(12,)``.
        control_period: :math:`T_s` [s].
        horizon: Look-ahead [s].
        steps: Look-ahead steps (each ``horizon / steps``).
        fraction: :math:`f` in (0, 1] [-].
        bandwidth: :math:`\\omega` [rad/s].
    """

    def __init__(
        self,
        system,
        selection,
        control_period: float,
        horizon: float = 0.6,
        steps: int = 12,
        fraction: float = 0.9,
        bandwidth: float = 8.0,
    ):
        self.system = system
        self.selection = np.asarray(selection, dtype=float)
        self.control_period = float(control_period)
        self.horizon = check_positive("retime_horizon", horizon)
        if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 1000:
            raise InvalidInputError("retime_steps", steps, "an integer in [1, 1000]")
        self.steps = steps
        if not 0.0 < fraction <= 1.0:
            raise InvalidInputError("retime_fraction", fraction, "a fraction in (0, 1]")
        self.fraction = float(fraction)
        self.bandwidth = check_positive("retime_bandwidth", bandwidth)
        self._theta = system.fmodel.theta_idx_v
        self._kinematics = TaskKinematics(system)
        self._lookahead = PositionLookahead(system, self.selection)
        #: ``"gram"``: the look-ahead through :mod:`~flexarm.control.laws.lookahead` where the
        #: law's inverse allows; ``"svd"``: the law's own ``pinv`` at every step (the reference).
        self.lookahead = "gram"
        #: Samples between two predictions of the path (the first node is every sample's own):
        #: one look-ahead step of plan time, ``horizon / steps / control_period``; 1: every sample.
        self.refresh = max(1, round(self.horizon / self.steps / self.control_period))
        self.trajectory = None
        self.reset()

    def start(self, trajectory) -> None:
        """The run's plan (``position(t)``, ``velocity(t)`` [m, m/s]), from ``t = 0``."""
        self.trajectory = trajectory
        self.reset()

    def reset(self) -> None:
        """:math:`\\tau = 0`, :math:`r = 1`, :math:`\\dot r = 0`."""
        self.tau, self.rate, self.rate_dot = 0.0, 1.0, 0.0
        self.last_target = 1.0
        self._path, self._age = None, 0

    def rate_needed(self, q, velocity_bound, pinv) -> float:
        """:math:`r^*` from configuration ``q`` (module docstring) [-].

        The first node is this sample's; the predicted nodes come from the path
        predicted at most ``refresh - 1`` samples ago, those within the horizon
        (:meth:`_predicted_path`).

        Args:
            q: The sampled configuration.
            velocity_bound: :math:`\\bar v` ``(n_theta,)`` [rad/s].
            pinv: ``pinv(J, svd)``, the law's inverse of :math:`J_{D\\theta}`.
        """
        inverse = LawInverse.of(pinv, self._lookahead.size) if self.lookahead == "gram" else None
        joint_rate = self._svd_rate(pinv) if inverse is None else self._gram_rate(inverse)
        cap = self.fraction * np.asarray(velocity_bound, dtype=float)
        first = joint_rate(q, self.trajectory.velocity(self.tau))
        if first is None:  # singular here: the law itself decides
            return 1.0
        if self._path is None or self._age >= self.refresh:
            self._path, self._age = self._predicted_path(q, first, joint_rate), 0
        self._age += 1
        tau0, needs = self._path
        h = self.horizon / self.steps
        ahead = (self.tau - tau0) / h  # steps of plan time since the path's first node
        # The nodes i with ahead < i <= steps + ahead: within the horizon, not yet passed.
        window = needs[int(np.floor(ahead)) + 1 : int(np.floor(self.steps + ahead + 1e-9)) + 1]
        return min(_rate(cap, np.abs(first)), _rate(cap, window), 1.0)

    def _predicted_path(self, q, first, joint_rate) -> tuple:
        """``(tau, needs)``: :math:`|J^{+}(q_i)S\\dot p(\\tau + ih)|` of the path from ``q`` [rad/s].

        ``steps`` steps, and as many more as the plan can advance before the next
        prediction (``refresh - 1`` samples at :math:`r \\le 1`); it stops before a
        singular configuration.
        """
        model, th = self.system.model, self._theta
        h = self.horizon / self.steps
        extra = int(np.ceil((self.refresh - 1) * self.control_period / h - 1e-9))
        needs, joint, v = [np.abs(first)], first, np.zeros(model.nv)
        for i in range(1, self.steps + extra + 1):
            v[th] = joint
            q = pin.integrate(model, q, h * v)
            joint = joint_rate(q, self.trajectory.velocity(self.tau + i * h))
            if joint is None:  # the plan runs into a singularity: look no further
                break
            needs.append(np.abs(joint))
        return self.tau, np.array(needs)

    def _gram_rate(self, inverse: LawInverse):
        """``joint_rate(q, p_dot)`` through the Gram matrix (:mod:`~flexarm.control.laws.lookahead`)."""
        lookahead = self._lookahead
        return lambda q, p_dot: lookahead.joint_rate(q, p_dot, inverse)

    def _svd_rate(self, pinv):
        """``joint_rate(q, p_dot)`` through the law's ``pinv`` of the full task Jacobian."""
        kin, rates = self._kinematics, np.zeros(12)

        def joint_rate(q, p_dot):
            rates[:3] = p_dot
            try:
                return pinv(kin.task_jacobian(q), None) @ (self.selection * rates)
            except SingularityError:
                return None

        return joint_rate

    def retimed(self, sample: ControlSample, velocity_bound, pinv) -> ControlSample:
        """The sample with the re-timed plan (and the plan advanced by one period).

        Args:
            sample: The control sample (its state gives :math:`q_k`).
            velocity_bound: :math:`\\bar v` [rad/s].
            pinv: As :meth:`rate_needed`.
        """
        T, traj = self.control_period, self.trajectory
        target = self.rate_needed(sample.state.q, velocity_bound, pinv)
        w = self.bandwidth
        rate, rate_dot = self.rate, self.rate_dot
        rate_ddot = w * w * (target - rate) - 2.0 * w * rate_dot
        rate_next = min(1.0, max(MIN_RATE, rate + T * rate_dot))
        tau, tau_next = self.tau, self.tau + T * rate
        z = sample.z_desired.copy()
        z[:3] = traj.position(tau)
        z_dot = np.zeros(12)
        z_dot[:3] = rate * traj.velocity(tau)
        z_dot_next = np.zeros(12)
        z_dot_next[:3] = rate_next * traj.velocity(tau_next)
        self.tau, self.rate, self.rate_dot = tau_next, rate_next, rate_dot + T * rate_ddot
        self.last_target = target
        return dataclasses.replace(
            sample, z_desired=z, z_desired_velocity=z_dot, z_desired_velocity_next=z_dot_next
        )


def _rate(cap: np.ndarray, need: np.ndarray) -> float:
    """:math:`\\min f\\bar v_j / |\\dot\\theta_j|` over the moving joints of ``need`` (1 if none) [-].

    Args:
        cap: :math:`f\\bar v` ``(n_theta,)`` [rad/s].
        need: :math:`|\\dot\\theta|` ``(n_theta,)`` or one row per node [rad/s].
    """
    ratio = np.divide(cap, need, out=np.full(need.shape, np.inf), where=need > 0)
    return min(float(ratio.min(initial=np.inf)), 1.0)
