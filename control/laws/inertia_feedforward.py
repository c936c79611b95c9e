"""Inertia feed-forward: the joint torque the planned motion asks for over the next period.

The velocity servo of eq. (24) produces torque only from a velocity error
:math:`\\Lambda(\\dot\\theta_c - \\dot\\theta)`. While the object accelerates, each
arm's joints therefore lag their command by about
:math:`\\Lambda^{-1}M_{\\theta\\theta}\\ddot\\theta`; the two arms lag differently
(their postures differ), and in a closed chain that difference loads the
grasp: the internal force swings during a fast motion although no internal
motion is commanded (``docs/controllers.md``). With :class:`InertiaFeedforward`
in the law's terms (``inertia_feedforward``, an
:class:`~flexarm.control.scenario.experiment.Experiment` field, off by default; not
in the paper) the hybrid law adds, at sample :math:`k`, the rigid-body torque of
the planned joint acceleration over the next period,

.. math::

    \\tau_{in,k} = M_{\\theta\\theta}(q_k)\\,\\ddot\\theta_d, \\qquad
    \\ddot\\theta_d = \\frac{J_{D\\theta}^{+}(\\hat q_{k+1})\\,S\\dot z_{d,k+1}
    - J_{D\\theta}^{+}(q_k)\\,S\\dot z_{d,k}}{T_s}, \\qquad
    \\hat q_{k+1} = q_k \\oplus T_s v_k

with :math:`M_{\\theta\\theta}` the actuated rows and columns of eq. (8)'s mass
matrix of the tree (both arms and the object halves, so each arm carries half
the object's inertia), :math:`J_{D\\theta}^{+}` the law's own inverse of eq. (30)
at the sampled and at the predicted configuration (:math:`\\oplus`:
``pin.integrate``), and :math:`S\\dot z_d` the position-controlled part of the
planned task velocity at this and the next sample. Both differences of
:math:`J^{+}` and :math:`\\dot z_d` are in it, so it also supplies the joint
accelerations of a straight Cartesian motion at constant speed.

*Decisions.* Flexible accelerations are taken as zero (the feed-forward
cannot know the links' vibration), and the Coriolis and centrifugal terms are
left out: measured on ``examples/panda_limits.toml``, adding
:math:`C(q, v)v` at the sampled velocity (flexible rates included) made the
internal-force swing larger, not smaller. A QP law's bound changes are not
fed forward either (a trial that differentiated the QP's correction
destabilised the loop with a stronger force integral). It is meant with
``velocity_feedforward`` on; where the planned velocity is zero at both
samples the torque is zero and nothing is computed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import ControlSample, trusted_output
from flexarm.control.laws.task_kinematics import TaskKinematics
from flexarm.control.laws.terms import FeedforwardStep, LawSetup, Term
from flexarm.state import SystemState

__all__ = ["InertiaFeedforward"]


class InertiaFeedforward(Term):
    """:math:`\\tau_{in}` of the module docstring, a ``feedforward_torque`` term.

    The law gives the joint acceleration to feed forward
    (``commanded_acceleration(sample, command, unconstrained, planned)``: the
    plan's own in the hybrid law, the QP's predicted change in the QP law) and
    its inverse of :math:`J_{D\\theta}` (``pinv(J, svd)``).

    Attributes:
        selection: Diagonal of :math:`S` ``(12,)`` (from the law, at setup).
        control_period: :math:`T_s` [s].
    """

    kinds = ("feedforward_torque",)
    needs_state = True

    def setup(self, law: LawSetup) -> None:
        self.system = law.system
        self.selection = np.asarray(law.selection, dtype=float)
        self.control_period = float(law.control_period)
        self._theta = law.system.fmodel.theta_idx_v
        self._kinematics = TaskKinematics(law.system)

    @trusted_output
    def feedforward_torque(self, step: FeedforwardStep) -> np.ndarray | None:
        """The torque of the sample [N m], or ``None`` (outside the loop, or the plan at rest)."""
        sample, law = step.sample, step.law
        if sample is None:
            return None
        planned = self.acceleration(sample, law.pinv)
        if planned is None:
            return None
        acc = law.commanded_acceleration(sample, step.command, step.unconstrained, planned)
        return self.torque(sample.state, acc)

    def acceleration(self, sample: ControlSample, pinv) -> np.ndarray | None:
        """:math:`\\ddot\\theta_d` ``(n_theta,)`` [rad/s^2], or ``None`` where the plan is at rest.

        Args:
            sample: The control sample (with its state and next planned velocity).
            pinv: ``pinv(J, svd)``, the law's inverse of :math:`J_{D\\theta}`.
        """
        now, nxt = sample.z_desired_velocity, sample.z_desired_velocity_next
        if now is None or nxt is None or sample.state is None:
            return None
        rate_now, rate_next = self.selection * now, self.selection * nxt
        if not (rate_now.any() or rate_next.any()):
            return None
        state, T = sample.state, self.control_period
        model = self.system.model
        q_next = pin.integrate(model, state.q, T * state.v)
        J_next = self._kinematics.task_jacobian(q_next)
        theta_now = pinv(sample.task_jacobian, sample.task_svd) @ rate_now
        theta_next = pinv(J_next, None) @ rate_next
        return (theta_next - theta_now) / T

    def torque(self, state: SystemState, acceleration) -> np.ndarray:
        """:math:`M_{\\theta\\theta}(q_k)\\,\\ddot\\theta` ``(n_theta,)`` [N m].

        Args:
            state: The sampled state (its eq. (8) mass matrix at :math:`q_k`).
            acceleration: :math:`\\ddot\\theta` ``(n_theta,)`` [rad/s^2].
        """
        th = self._theta
        return state.M[np.ix_(th, th)] @ acceleration
