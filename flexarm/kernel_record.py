"""What crosses the compiled kernel's boundary: its configuration, and what it returns.

In: the keyword arguments of ``flexarm._kernel.StepKernel`` built from a
:class:`~flexarm.cooperative.CooperativeSystem` (the model as Pinocchio's binary
serialization, index sets, springs, the object; :data:`STEP_SOLVERS`). Out:
:class:`Period` (:meth:`flexarm.kernel.StepKernel.advance`), :class:`Sensors`
(:meth:`~flexarm.kernel.StepKernel.sense`) and :class:`SampleRecord`, the record
arrays of a run that :meth:`~flexarm.kernel.StepKernel.record` fills in place;
:mod:`flexarm.kernel` re-exports them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .system_cache import dynamics_key, system_memo

__all__ = ["STEP_SOLVERS", "Period", "SampleRecord", "Sensors"]

#: How :class:`StepKernel` solves the step's KKT system (``step_solver``).
STEP_SOLVERS = ("tree", "proxsuite")


def _model_bytes(model: pin.Model) -> bytes:
    """Pinocchio's binary serialization of ``model`` (what the kernel loads)."""
    buf = pin.serialization.StreamBuffer()
    model.saveToBinary(buf)
    return buf.tobytes()


def _kernel_args(system, step: tuple, qp: tuple, step_solver: str) -> dict:
    """The keyword arguments of ``flexarm._kernel.StepKernel`` for ``system``.

    Args:
        system: The cooperative system.
        step: ``(dt, beta, damping, implicit_springs)``, checked.
        qp: ``(eps_abs, rank_tol, max_iter)``, checked.
        step_solver: One of :data:`STEP_SOLVERS`.
    """
    dt, beta, damping, implicit_springs = step
    eps_abs, rank_tol, max_iter = qp
    key = ("kernel_args", *dynamics_key(system))
    return dict(
        **system_memo(system, key, lambda: _system_args(system)),
        dt=dt,
        beta=beta,
        damping=damping,
        implicit_springs=implicit_springs,
        eps_abs=eps_abs,
        rank_tol=rank_tol,
        max_iter=max_iter,
        step_solver=step_solver,
    )


def _system_args(system) -> dict:
    """The arguments of ``flexarm._kernel.StepKernel`` that only ``system`` gives (read-only).

    Made once per system (:func:`flexarm.system_cache.system_memo`): the model's archive
    alone costs a serialization of every body.
    """
    fm, obj = system.fmodel, system.object
    ev = fm.e_idx_v
    jd = getattr(fm, "joint_dynamics", None)
    none = np.zeros(0)
    args = dict(
        model=_model_bytes(system.model),
        constrained=[int(i) for i in system.constrained_idx],
        object_frames=[int(a.object_frame) for a in system.arms],
        theta_idx_v=[int(i) for i in fm.theta_idx_v],
        e_idx_v=[int(i) for i in ev],
        e_idx_q=[int(i) for i in fm.e_idx_q],
        K_ee=np.ascontiguousarray(fm.K[np.ix_(ev, ev)]),
        C_ee=np.ascontiguousarray(fm.C[np.ix_(ev, ev)]),
        e_rest=np.array(fm.e_rest, dtype=float),
        object_mass=obj.mass,
        object_inertia=np.array(obj.inertia, dtype=float),
        grasp1=np.array(obj.grasp_placements[0].translation),
        grasp2=np.array(obj.grasp_placements[1].translation),
        joint_damping=none if jd is None else np.array(jd.damping, dtype=float),
        joint_friction=none if jd is None else np.array(jd.friction, dtype=float),
        friction_band=1e-3 if jd is None else jd.velocity_band,
    )
    for value in args.values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return args


class Period(NamedTuple):
    """What :meth:`StepKernel.advance` returns for ``n`` steps.

    Attributes:
        closure_max: Largest closure error :math:`\\max|c(q)|` over the period
            (after each step, all six directions) [m or rad].
        closure_last: The same at the end of the period.
        impulse: Last constraint impulse :math:`\\mu` (selected rows) [N s, N m s].
        f_r: Last internal force :math:`\\mu/\\Delta t`, ``(6,)`` world-aligned [N, N m].
        iterations: ProxSuite iterations of the last step.
    """

    closure_max: float
    closure_last: float
    impulse: np.ndarray
    f_r: np.ndarray
    iterations: int


class Sensors(NamedTuple):
    """The wrist-sensor solve of :meth:`StepKernel.sense` (as :class:`~flexarm.dynamics.ForwardDynamics`).

    Attributes:
        ddq: Accelerations [rad/s^2, m/s^2].
        f_r: Internal force, world-aligned at the object frame, ``(6,)`` [N, N m].
        f_b: Wrench of each hand on the object at :math:`O_{bi}`, ``(2, 6)``.
        f_h: The same at the hand frames (the wrist sensors), ``(2, 6)``.
        rank: Rank of the constraint rows.
    """

    ddq: np.ndarray
    f_r: np.ndarray
    f_b: np.ndarray
    f_h: np.ndarray
    rank: int


class SampleRecord(NamedTuple):
    """The record arrays of a run on the kernel (row ``k``: control sample ``k``).

    Made by :meth:`StepKernel.sample_record`; :meth:`StepKernel.record` fills
    them in place. ``task_jacobian`` and ``svd`` hold the latest sample only.

    Attributes:
        z: Task positions ``(n, 12)`` [m, rad] (internal parts in the object frame).
        h: Task forces ``(n, 12)`` [N, N m].
        rotation_object_to_world: :math:`R_a` ``(n, 3, 3)``.
        f_r: Solver internal force, world-aligned at the object frame ``(n, 6)`` [N, N m].
        q: Configurations ``(n, nq)`` [rad, m].
        theta_dot: Actuated joint rates ``(n, n_theta)`` [rad/s].
        tau: Servo torque held from each sample on ``(n, n_theta)`` [N m].
        closure: Largest closure error of the period before each sample ``(n,)`` [m, rad].
        task_jacobian: :math:`J_{D\\theta}` ``(12, n_theta)`` (eq. 30).
        svd: Its thin SVD ``(U, s, Vt)``.
        handle: The C++ binding of these arrays.
    """

    z: np.ndarray
    h: np.ndarray
    rotation_object_to_world: np.ndarray
    f_r: np.ndarray
    q: np.ndarray
    theta_dot: np.ndarray
    tau: np.ndarray
    closure: np.ndarray
    task_jacobian: np.ndarray
    svd: tuple
    handle: object
