"""Friction feed-forward: the URDF joint friction of the commanded motion (not in the paper).

A joint with the URDF's viscous damping :math:`c` and Coulomb friction
:math:`F_c` (:mod:`flexarm.joint_dynamics`) takes part of the servo torque for
itself, and the proportional task loop stops short of its target. With
:class:`FrictionFeedforward` in the law's terms (``friction_feedforward`` of an
:class:`~flexarm.control.scenario.experiment.Experiment`; off by default) the law
adds, over the next period, the friction torque of the commanded *motion*

.. math::

    \\tau_{fr} = c\\,v + F_c\\tanh(v/v_b), \\qquad v = \\dot\\theta_c - \\dot\\theta_h,

the command less its force part: :math:`\\dot\\theta_z + \\dot\\theta_n` (position
and posture parts) in the hybrid law, :math:`x - \\dot\\theta_h` in the QP law
(:attr:`~flexarm.control.laws.terms.FeedforwardStep.motion`).

*Decision.* The force part is left out: in the velocity-servo scheme it asks for
a torque, not a motion, and compensating it as friction corrupted the internal
moments (measured on the UR5 pair: :math:`N_{rx}` off by 1.9 N m). On a system
without joint dynamics the term is inactive.
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.interface import trusted_output
from flexarm.control.laws.terms import FeedforwardStep, LawSetup, Term

__all__ = ["FrictionFeedforward"]


class FrictionFeedforward(Term):
    """The feed-forward torque :math:`\\tau_{fr}` (module docstring).

    Attributes:
        joint_dynamics: The URDF's :class:`~flexarm.joint_dynamics.JointDynamics`
            of the actuated joints (``None``: none, the term is inactive).
    """

    kinds = ("feedforward_torque",)

    def setup(self, law: LawSetup) -> None:
        self.joint_dynamics = law.system.fmodel.joint_dynamics
        self.active = self.joint_dynamics is not None

    def torque(self, motion_rate) -> np.ndarray:
        """:math:`c\\,v + F_c\\tanh(v/v_b)` at ``motion_rate`` :math:`v` ``(n_theta,)`` [rad/s] [N m]."""
        return -self.joint_dynamics.torque(motion_rate)

    @trusted_output
    def feedforward_torque(self, step: FeedforwardStep) -> np.ndarray:
        """:meth:`torque` at the step's commanded motion [N m]."""
        return self.torque(step.motion)
