"""Null-space posture task for redundant arms (not in the paper).

An arm with more joints than its hand's task needs has self-motion that the
hybrid controller's pseudo-inverse (eqs. 27-30) leaves unregulated: under
gravity the velocity servos (eq. 24) let it drift. The posture task adds, per
arm :math:`i`,

.. math::

    \\dot\\theta_{c,i} \\mathrel{+}= (I - J_{bi\\theta}^{+}J_{bi\\theta})\\,
    K_n\\,(\\theta_{n,i} - \\theta_i)

with :math:`J_{bi\\theta}` the arm's object-frame Jacobian in its joints. The
projector is built from the SVD truncated to the rank the Jacobian has at the
nominal posture, :math:`N = V_2V_2^T` (:math:`V_2`: right singular vectors
beyond that rank). Because :math:`J_{D\\theta}` of eq. (30) is
:math:`HU^T\\mathrm{diag}(J_{b1\\theta}, J_{b2\\theta})` with :math:`HU^T`
invertible, the added rate lies in the null space of :math:`J_{D\\theta}`:
it moves neither the object nor the internal coordinates, and it is orthogonal
to the force part :math:`J_{D\\theta}^T(\\dots)`.

*Decisions:* the nominal posture :math:`\\theta_n` defaults to the joint angles
of the grasp configuration (``system.q0``). The default gain is
:data:`DEFAULT_POSTURE_GAIN` = 10 1/s on redundant arms (more joints than the
rank of :math:`J_{bi\\theta}`) and 0 on the others, whose null space is empty:
on them nothing is computed, so their results are bit-identical to a run
without the task. With a held-joint servo the sampled loop
:math:`e_{k+1} = (1 - K_nT_s)e_k` is stable for :math:`K_n < 2/T_s`; larger
gains are refused. Under gravity the posture settles at
:math:`\\theta_n - (\\Lambda K_n)^{-1} N g`: the steady error falls with the
servo gain times :math:`K_n`.

:class:`PostureTerm` is the task as a ``joint_rate`` term of the hybrid law
(:mod:`flexarm.control.laws.terms`), its default term: built at the law's setup,
inactive (nothing computed) where no arm is redundant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import trusted_output
from flexarm.control.laws.terms import LawSetup, TaskStep, Term
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector
from flexarm.state import SystemState
from flexarm.system_cache import system_memo

__all__ = [
    "DEFAULT_POSTURE_GAIN",
    "PostureTask",
    "PostureTerm",
    "check_posture_gain",
    "joint_angles",
    "posture_task",
    "theta_q_indices",
]

#: Default null-space gain :math:`K_n` on redundant arms [1/s].
DEFAULT_POSTURE_GAIN = 10.0
_RANK_TOL = 1e-9


def joint_angles(system: CooperativeSystem, q) -> np.ndarray:
    """The actuated joint coordinates :math:`\\theta` of ``q``, ``(n_theta,)`` [rad or m].

    One-coordinate joints give their coordinate; continuous (cos, sin) joints
    their angle.
    """
    fm = system.fmodel
    out = np.empty(fm.n_theta)
    for k, (idx_q, nq) in enumerate(_theta_coordinates(system)):
        if nq == 1:
            out[k] = q[idx_q]
        else:
            out[k] = np.arctan2(q[idx_q + 1], q[idx_q])
    return out


def theta_q_indices(system: CooperativeSystem) -> np.ndarray | None:
    """Indices in ``q`` of the actuated joints if each has one coordinate (else ``None``).

    Then ``q[idx]`` is :func:`~flexarm.control.laws.posture.joint_angles` without its
    per-call joint lookup (the scenario's loop records it at every sample). Found once
    per system (:func:`flexarm.system_cache.system_memo`; a read-only array).
    """
    return system_memo(system, ("theta_q_indices",), lambda: _theta_q_indices(system))


def _theta_q_indices(system: CooperativeSystem) -> np.ndarray | None:
    model = system.model
    idx = []
    for iv in system.fmodel.theta_idx_v:
        j = next(j for j in range(1, model.njoints) if model.joints[j].idx_v == int(iv))
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            return None
        idx.append(model.joints[j].idx_q)
    out = np.array(idx, dtype=int)
    out.flags.writeable = False
    return out


def _theta_coordinates(system: CooperativeSystem) -> tuple[tuple[int, int], ...]:
    """``(idx_q, nq)`` of each actuated joint, in ``theta_idx_v`` order (once per system)."""

    def find():
        model = system.model
        joint_of_v = _joint_of_v(model)
        joints = [model.joints[joint_of_v[int(iv)]] for iv in system.fmodel.theta_idx_v]
        return tuple((int(jm.idx_q), int(jm.nq)) for jm in joints)

    return system_memo(system, ("theta_coordinates",), find)


def _joint_of_v(model) -> dict[int, int]:
    return {
        k: j
        for j in range(1, model.njoints)
        for k in range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv)
    }


@dataclass(frozen=True, eq=False)
class PostureTask:
    """The per-arm null-space posture task (see the module docstring).

    Attributes:
        gain: :math:`K_n` per actuated joint ``(n_theta,)`` [1/s].
        nominal: :math:`\\theta_n` ``(n_theta,)`` [rad or m].
        q_nominal: A configuration holding :math:`\\theta_n` (deflections of ``q0``).
        arm_columns: For each arm, its joints' positions in :math:`\\theta`.
        arm_ranks: Rank of each arm's :math:`J_{bi\\theta}` at the nominal posture.
        active_arms: The arms the task acts on (redundant, non-zero gain).
    """

    gain: np.ndarray
    nominal: np.ndarray
    q_nominal: np.ndarray
    arm_columns: tuple[np.ndarray, ...]
    arm_ranks: tuple[int, ...]
    active_arms: tuple[int, ...]

    @property
    def active(self) -> bool:
        """Whether the task adds anything."""
        return bool(self.active_arms)

    def error(self, state: SystemState) -> np.ndarray:
        """:math:`\\theta_n - \\theta` on the manifold (``pin.difference``) [rad or m]."""
        fm = state.system.fmodel
        return pin.difference(state.model, state.q, self.q_nominal)[fm.theta_idx_v]

    def rate(self, state: SystemState) -> np.ndarray:
        """The added command :math:`N K_n(\\theta_n - \\theta)` ``(n_theta,)`` [rad/s]."""
        out = np.zeros(self.gain.size)
        err = self.gain * self.error(state)
        for i in self.active_arms:
            cols = self.arm_columns[i]
            arm = state.system.arms[i]
            J = state.J_object[i][:, arm.theta_idx_v]
            _, _, Vt = np.linalg.svd(J, full_matrices=True)
            V2 = Vt[self.arm_ranks[i] :].T
            out[cols] = V2 @ (V2.T @ err[cols])
        return out


def posture_task(
    system: CooperativeSystem,
    control_period: float,
    gain=None,
    nominal=None,
) -> PostureTask:
    """Build the :class:`PostureTask` of a system.

    Args:
        system: The cooperative system.
        control_period: Sample time :math:`T_s` [s] (bounds the gain).
        gain: :math:`K_n` [1/s], a scalar or ``(n_theta,)``, each ``>= 0`` and
            ``< 2/T_s``; ``None``: :data:`DEFAULT_POSTURE_GAIN` on redundant arms,
            0 elsewhere; 0 turns the task off.
        nominal: :math:`\\theta_n` ``(n_theta,)`` [rad or m]; ``None``: the joint
            angles of ``system.q0``.

    Raises:
        InvalidInputError: a gain that is negative, non-finite, of the wrong size
            or at least :math:`2/T_s`; a nominal posture of the wrong size.
    """
    fm = system.fmodel
    theta_pos = {int(iv): k for k, iv in enumerate(fm.theta_idx_v)}
    columns = tuple(
        np.array([theta_pos[int(iv)] for iv in arm.theta_idx_v], dtype=int) for arm in system.arms
    )
    q_nom = _nominal_configuration(system, nominal)
    ranks = _arm_ranks(system, q_nom)
    redundant = [columns[i].size > ranks[i] for i in range(len(columns))]
    K = _posture_gain(gain, fm.n_theta, columns, redundant, control_period)
    active = tuple(i for i, cols in enumerate(columns) if redundant[i] and np.any(K[cols] != 0.0))
    return PostureTask(K, joint_angles(system, q_nom), q_nom, columns, tuple(ranks), active)


def _nominal_configuration(system: CooperativeSystem, nominal) -> np.ndarray:
    """``system.q0`` with the actuated joints at ``nominal`` [rad or m] (``None``: ``q0``)."""
    q_nom = system.q0.copy()
    if nominal is None:
        return q_nom
    fm = system.fmodel
    nominal = as_finite_vector("nominal_posture", nominal, fm.n_theta)
    for k, (idx_q, nq) in enumerate(_theta_coordinates(system)):
        if nq == 1:
            q_nom[idx_q] = nominal[k]
        else:
            q_nom[idx_q : idx_q + 2] = np.cos(nominal[k]), np.sin(nominal[k])
    return q_nom


def _arm_ranks(system: CooperativeSystem, q) -> tuple[int, ...]:
    """Rank of each arm's :math:`J_{bi\\theta}` at ``q`` (once per system and ``q``)."""
    q = system.fmodel.check_q(q)
    return system_memo(system, ("arm_ranks", q.tobytes()), lambda: _ranks_at(system, q))


def _ranks_at(system: CooperativeSystem, q) -> tuple[int, ...]:
    state = SystemState(system, q)
    ranks = []
    for i, arm in enumerate(system.arms):
        J = state.J_object[i][:, arm.theta_idx_v]
        sv = np.linalg.svd(J, compute_uv=False)
        ranks.append(int(np.sum(sv > _RANK_TOL * max(sv[0], 1.0))))
    return tuple(ranks)


def _posture_gain(gain, n: int, columns, redundant, control_period: float) -> np.ndarray:
    """:math:`K_n` ``(n,)`` [1/s] from ``gain`` (``None``: the default on redundant arms)."""
    if gain is None:
        K = np.zeros(n)
        for i, cols in enumerate(columns):
            if redundant[i]:
                K[cols] = DEFAULT_POSTURE_GAIN
    else:
        K = check_posture_gain(gain)
        K = np.full(n, float(K)) if K.ndim == 0 else as_finite_vector("posture_gain", K, n)
    limit = 2.0 / control_period
    if np.any(K >= limit):
        raise InvalidInputError(
            "posture_gain",
            gain,
            f"gains below 2/T_s = {limit:g} 1/s (the sampled posture loop is unstable above)",
        )
    return K


def check_posture_gain(gain) -> np.ndarray:
    """``gain`` as an array of finite gains >= 0 [1/s] (any shape), else an InvalidInputError."""
    try:
        K = np.asarray(gain, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("posture_gain", gain, "finite gains >= 0 [1/s]") from exc
    if not np.all(np.isfinite(K)) or np.any(K < 0):
        raise InvalidInputError("posture_gain", gain, "finite gains >= 0 [1/s]")
    return K


class PostureTerm(Term):
    """The posture task as a ``joint_rate`` term of the hybrid law (:mod:`flexarm.control.laws.terms`).

    Built at the law's setup (:func:`posture_task` with the law's system and
    :math:`T_s`); inactive where no arm is redundant or the gain is 0, and then
    nothing is computed.

    Args:
        gain: :math:`K_n` [1/s] as in :func:`posture_task` (``None``: the default).
        nominal: :math:`\\theta_n` ``(n_theta,)`` [rad or m] (``None``: from ``q0``).

    Attributes:
        task: The :class:`PostureTask` (after setup).
    """

    kinds = ("joint_rate",)

    def __init__(self, gain=None, nominal=None):
        if gain is not None:
            check_posture_gain(gain)  # its size is checked at setup
        self._gain, self._nominal = gain, nominal

    def setup(self, law: LawSetup) -> None:
        self.task = posture_task(law.system, law.control_period, self._gain, self._nominal)
        self.active = self.task.active
        self.needs_state = self.active

    def rate(self, state: SystemState) -> np.ndarray:
        """:meth:`PostureTask.rate` [rad/s]."""
        return self.task.rate(state)

    def error(self, state: SystemState) -> np.ndarray:
        """:meth:`PostureTask.error` [rad or m]."""
        return self.task.error(state)

    @trusted_output
    def joint_rate(self, step: TaskStep) -> np.ndarray:
        """The null-space rate at the step's state [rad/s]."""
        return self.task.rate(step.state)
