"""Gravity compensation: the arms' gravity torque added to the servo's (not in the paper).

With :class:`GravityCompensation` in the law's terms (``gravity_compensation``
of an :class:`~flexarm.control.scenario.experiment.Experiment`; off by default)
the servo torque of eq. (24) becomes

.. math::

    \\tau = \\Lambda(\\dot\\theta_c - \\dot\\theta) + g_\\theta(q), \\qquad g_\\theta = L^T g(q),

:math:`g(q)` eq. (8)'s gravity term of the tree model (both arms and their
halves of the object) at the sampled configuration, deflections included. It is
a ``sample_torque`` (:mod:`flexarm.control.laws.terms`): applied from the sample
on, so that the wrist sensors of that sample already see it, and held over the
period like the command. It changes only the steady state: without it, holding
the weight takes a velocity error :math:`\\dot\\theta_c = \\Lambda^{-1}g_\\theta`,
which the position loop can only produce from a pose error
:math:`\\approx J\\Lambda^{-1}g_\\theta/K_{zp}` (centimetres on a 3-D arm); with
it, the servo only supplies what the task laws ask for. ADAM's joints are
vertical, so :math:`g_\\theta = 0` and the term changes nothing there.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import trusted_output
from flexarm.control.laws.terms import LawSetup, Term
from flexarm.state import SystemState

__all__ = ["GravityCompensation"]


class GravityCompensation(Term):
    """The sample torque :math:`g_\\theta(q)` (module docstring)."""

    kinds = ("sample_torque",)
    needs_state = True

    def setup(self, law: LawSetup) -> None:
        self.model = law.system.model
        self.theta = law.system.fmodel.theta_idx_v
        self._data = self.model.createData()

    @trusted_output
    def sample_torque(self, state: SystemState) -> np.ndarray:
        """:math:`g_\\theta(q)` ``(n_theta,)`` [N m] at ``state.q``."""
        g = pin.computeGeneralizedGravity(self.model, self._data, state.q)
        return g[self.theta].copy()
