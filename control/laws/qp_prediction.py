"""The QP law's next command, predicted: what its inertia feed-forward accelerates toward.

With ``inertia_feedforward`` on, the pseudo-inverse hybrid law feeds forward
the planned joint acceleration :math:`\\ddot\\theta_d`
(:mod:`flexarm.control.laws.inertia_feedforward`). The QP law's command is not the
plan's where a bound acts: a joint slowing at its position bound, another
taking over its motion. Feeding forward the plan there pushes a held joint
and leaves the others' change to the servo's velocity error, which the grasp
feels. :class:`CommandPredictor` therefore predicts the QP's own command at
the next sample,

.. math::

    \\hat x_{k+1} = \\mathrm{QP}_{k+1}(\\hat c_{k+1}), \\qquad
    \\hat c_{k+1} = c_k + T_s\\,\\ddot\\theta_d, \\qquad
    \\hat\\theta_{k+1} = \\theta_k + T_s x_k,

the QP of :mod:`flexarm.control.laws.qp_law` (this sample's :math:`J_{D\\theta}` and
metric) with the bounds at the predicted joint angles, and the law feeds
forward :math:`M_{\\theta\\theta}(\\hat x_{k+1} - x_k)/T_s`. Where
:math:`\\hat c_{k+1}` lies strictly inside the predicted box, no QP is solved
and, with :math:`x_k = c_k`, this is the plan's acceleration (to rounding).

*Decisions.* Only the plan's change enters :math:`\\hat c_{k+1}`: the
feedback parts of the command are held. A trial that also predicted the
position loop's drift :math:`J^{+}SK_{zp}(\\dot z_d - J x_k)T_s` changed
nothing measurable, and one that differenced the commands themselves (feedback
included) destabilised the loop. The prediction has its own ProxSuite QP, so
that the law's warm start is untouched. Measured on a slow motion of the
limit scenario's pair that drives arm 1's wrist to its position limit
(``docs/controllers.md``), the internal-force swing falls from 2.2 N (no
feed-forward) and 2.2 N (the plan's) to 0.55 N (this one), and to 0.13 N with
``position_gain`` 0.02.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flexarm.control.laws.box_qp import WarmBoxQP
from flexarm.control.laws.interface import ControlSample

__all__ = ["CommandPredictor"]


class CommandPredictor:
    """:math:`\\hat x_{k+1}` for one :class:`~flexarm.control.laws.qp_law.QPHybridController`.

    Args:
        law: The QP law (its ``build`` and ``inside_box`` are used).

    Attributes:
        inside: Whether the last :math:`\\hat c_{k+1}` lay strictly inside the
            predicted box (then no QP was solved and it is the prediction).
    """

    def __init__(self, law):
        self.law = law
        self._qp = WarmBoxQP(law.servo_gain.size, law.eps_abs)
        self.inside = True

    def reset(self) -> None:
        """Forget the warm start (a new run)."""
        self._qp.reset()

    def predict(self, sample: ControlSample, command, unconstrained_next) -> np.ndarray:
        """:math:`\\hat x_{k+1}` [rad/s] for :math:`\\hat c_{k+1}` = ``unconstrained_next``.

        Args:
            sample: The control sample :math:`k`.
            command: :math:`x_k` [rad/s].
            unconstrained_next: :math:`\\hat c_{k+1}` [rad/s].
        """
        law = self.law
        theta_next = sample.theta + law.control_period * command
        nxt = dataclasses.replace(sample, theta=theta_next, theta_dot=command)
        c = unconstrained_next
        inside = law.inside_box(nxt, c)
        self.inside = inside
        if inside:
            return c
        problem = law.build(nxt, c)
        res = self._qp.solve(problem)
        if WarmBoxQP.solved(res):
            return np.clip(np.array(res.x), problem.lower, problem.upper)
        return np.clip(c, problem.lower, problem.upper)
