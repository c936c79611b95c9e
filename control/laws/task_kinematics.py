""":math:`J_{D\\theta}` (eq. 30) at a configuration other than the sample's, from kinematics only.

The look-aheads of the laws (:mod:`flexarm.control.laws.inertia_feedforward`: the
next sample's predicted configuration; :mod:`flexarm.control.laws.retiming`: a dozen
configurations along the plan) need the task Jacobian and nothing else. A
:class:`~flexarm.state.SystemState` update runs ``pin.computeAllTerms`` (mass
matrix, nonlinear terms, accelerations): 68 us on the Panda pair, against 4 us
for ``pin.computeJointJacobians`` and the two object frames, which give the
same Jacobians bit for bit.

:func:`jacobian_rank` is the rank a law keeps of :math:`J_{D\\theta}` and the task
directions it can move; :func:`rest_jacobian_rank` its value at ``system.q0``, found
once per system (:func:`flexarm.system_cache.system_memo`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import task_jacobian, task_jacobian_from
from flexarm.cooperative import CooperativeSystem
from flexarm.state import SystemState
from flexarm.system_cache import system_memo
from flexarm.workspace import absolute_rotation

__all__ = ["TaskKinematics", "jacobian_rank", "rest_jacobian_rank"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class TaskKinematics:
    """:meth:`task_jacobian` at any configuration, with its own ``pin.Data``.

    Args:
        system: The cooperative system.
    """

    def __init__(self, system: CooperativeSystem):
        self.system = system
        self._data = system.model.createData()
        self._frames = [arm.object_frame for arm in system.arms]
        self._theta = system.fmodel.theta_idx_v

    def task_jacobian(self, q) -> np.ndarray:
        """:math:`J_{D\\theta}(q)` ``(12, n_theta)``, as :func:`~flexarm.control.laws.interface.task_jacobian`."""
        model, data = self.system.model, self._data
        pin.computeJointJacobians(model, data, q)  # forward kinematics included
        jacobians = [pin.getFrameJacobian(model, data, f, _LWA) for f in self._frames]
        R1, R2 = (pin.updateFramePlacement(model, data, f).rotation for f in self._frames)
        return task_jacobian_from(jacobians, self._theta, absolute_rotation(R1, R2))


def jacobian_rank(J) -> tuple[int, np.ndarray]:
    """The rank of :math:`J_{D\\theta}` and its non-zero rows (the controllable directions).

    Singular values and row norms above :math:`10^{-9}` of the largest (at least 1)
    count. Returns ``(rank, controllable)``, the latter ``(12,)`` bool, read-only.
    """
    sv = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * max(sv[0], 1.0)))
    row_norm = np.linalg.norm(J, axis=1)
    controllable = row_norm > 1e-9 * max(row_norm.max(), 1.0)
    controllable.flags.writeable = False
    return rank, controllable


def rest_jacobian_rank(system: CooperativeSystem) -> tuple[int, np.ndarray]:
    """:func:`jacobian_rank` at ``system.q0`` (once per system and ``q0``)."""
    key = ("rest_jacobian_rank", system.q0.tobytes())
    return system_memo(
        system, key, lambda: jacobian_rank(task_jacobian(SystemState(system, system.q0)))
    )
