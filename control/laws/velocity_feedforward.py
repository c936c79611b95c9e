"""Velocity feed-forward: the planned task velocity added to the position law (not in the paper).

The position part of eq. (29) is a proportional law, :math:`J_{D\\theta}^{+}SK_{zp}e_z`:
following a moving reference it lags by :math:`\\dot z_d/K_{zp}`. With
:class:`VelocityFeedforward` in the law's terms (``velocity_feedforward`` of an
:class:`~flexarm.control.scenario.experiment.Experiment`, off by default) the
position-controlled part of the planned task velocity is added to the task rate,

.. math::

    S K_{zp} e_z \\;\\to\\; S K_{zp} e_z + S\\dot z_d,

so that the law follows the plan without that lag. A sample without a planned
velocity (``z_desired_velocity`` ``None``) adds nothing.
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.interface import trusted_output
from flexarm.control.laws.terms import LawSetup, TaskStep, Term
from flexarm.input_checks import as_finite_vector

__all__ = ["VelocityFeedforward"]


class VelocityFeedforward(Term):
    """The task rate :math:`S\\dot z_d` (module docstring).

    Attributes:
        selection: Diagonal of :math:`S` ``(12,)`` (from the law, at setup).
    """

    kinds = ("task_rate",)

    def setup(self, law: LawSetup) -> None:
        self.selection = law.selection

    @trusted_output
    def task_rate(self, step: TaskStep) -> np.ndarray | None:
        """:math:`S\\dot z_d` ``(12,)`` [m/s, rad/s], or ``None`` without a planned velocity."""
        if step.z_desired_velocity is None:
            return None
        return self.selection * as_finite_vector("z_desired_velocity", step.z_desired_velocity, 12)
