"""A run's result: its time series, the reported columns and the CSV file.

:class:`ExperimentResult` holds a run of the section-6 scenario sampled at the
control instants; :func:`report_columns` and :func:`reference_columns` derive
the reported :data:`CSV_COLUMNS` from a run's record for all samples at once
(the nonlinear plant on either path and the compliant glue share them), and
:func:`write_csv` writes them. Reported coordinates are in the object's
initial frame :math:`\\Sigma_a(0)` (see :mod:`flexarm.control.scenario.run`).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexarm.control.laws.posture import joint_angles, theta_q_indices
from flexarm.control.scenario.experiment import theta_names
from flexarm.exceptions import InvalidInputError
from flexarm.joints import bounded_joints, limit_violations, limits_key
from flexarm.system_cache import system_memo
from flexarm.workspace import rotation_vectors

__all__ = [
    "CSV_COLUMNS",
    "ExperimentResult",
    "experiment_result",
    "joint_columns",
    "reference_columns",
    "report_columns",
    "write_csv",
]

#: Columns of the CSV files written by :func:`write_csv`.
CSV_COLUMNS = (
    "t", "x_a", "y_a", "gamma_a", "F_rx", "F_ry", "N_rz",
    "delta_y13", "delta_z13", "delta_y15", "delta_z15",
    "delta_y23", "delta_z23", "delta_y25", "delta_z25",
)  # fmt: skip


class ExperimentResult(NamedTuple):
    """Time series of one run, sampled at the control instants.

    Attributes:
        law: Control law used.
        t: Sample times [s].
        z: Task position vectors ``(N, 12)`` (world / object frame) [m, rad].
        h: Task force vectors ``(N, 12)`` [N, N m].
        f_r_solver: Internal force from the closed-chain solve, object frame ``(N, 6)``.
        deflections: Deflections ``(N, n_e)`` in ``e_idx_v`` order [m].
        report: Columns of :data:`CSV_COLUMNS` ``(N, 15)``.
        closure: Largest closure error over each period [m or rad], ``(N,)``.
        references: Desired ``y_a`` [m], ``F_rx`` [N], ``N_rz`` [N m] per sample ``(N, 3)``.
        command: Velocity commands :math:`\\dot\\theta_c` ``(N, n_theta)`` [rad/s].
        theta: Joint angles :math:`\\theta` ``(N, n_theta)`` [rad] (``theta_idx_v`` order).
        theta_dot: Joint velocities :math:`\\dot\\theta` ``(N, n_theta)`` [rad/s].
        joint_names: Names of the actuated joints, in that order.
        command: Velocity commands ``(N, n_theta)`` [rad/s].
        limit_violations: Number of actuated joints outside their URDF limits
            at each sample ``(N,)`` (:func:`flexarm.joints.limit_violations`).
        configurations: ``q`` at each sample ``(N, nq)`` (for playback).
        motion_target: Desired object position at each sample, world ``(N, 3)`` [m].
        law_log: Per-sample quantities the control law recorded (its ``log()``,
            :mod:`flexarm.control.laws.interface`), such as the QP law's active bounds and
            task-rate error; ``None`` for a law without one.
        feedforward_torque: The law's feed-forward torque of each sample
            ``(N, n_theta)`` [N m] (zeros where it gave none), or ``None``.
        rest: How the run reached its closed-loop rest before ``t = 0``
            (:class:`flexarm.control.scenario.sample_log.RestStart`; ``None``: not settled).
        warnings: Messages about the run's validity (deflections outside the
            small-deflection range, :mod:`flexarm.deflection_range`); empty if none.
    """

    law: str
    t: np.ndarray
    z: np.ndarray
    h: np.ndarray
    f_r_solver: np.ndarray
    deflections: np.ndarray
    report: np.ndarray
    closure: np.ndarray
    references: np.ndarray
    command: np.ndarray
    theta: np.ndarray | None = None
    theta_dot: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    limit_violations: np.ndarray | None = None
    configurations: np.ndarray | None = None
    motion_target: np.ndarray | None = None
    law_log: dict | None = None
    feedforward_torque: np.ndarray | None = None
    rest: tuple | None = None
    warnings: tuple[str, ...] = ()

    def column(self, name: str) -> np.ndarray:
        """One CSV column by name."""
        return self.report[:, CSV_COLUMNS.index(name)]


def experiment_result(
    system, law: str, desired, log, rotation_initial, law_log=None, f_r_object=None
) -> ExperimentResult:
    """The :class:`ExperimentResult` of a run from its record, all samples at once (every plant).

    Args:
        system: The cooperative system.
        law: The run's name (the law's).
        desired: The run's :class:`~flexarm.control.scenario.sample_loop.DesiredTask`
            (its first ``len(log.q)`` samples are the run's: a run can end early).
        log: The :class:`~flexarm.control.scenario.sample_log.SampleLog`.
        rotation_initial: :math:`R_a(0)` ``(3, 3)``.
        law_log: The law's ``log()`` (``None``: none).
        f_r_object: The internal force in the object frame ``(n, 6)`` [N, N m]
            (default: the record's solver force ``log.f_r`` rotated by :math:`R_a^T`).
    """
    fm = system.fmodel
    n = log.q.shape[0]
    t, z_d = desired.t[:n], desired.z[:n, :3]
    R_a = log.rotation_object_to_world
    report = report_columns(system, t, log.z, log.h, R_a, log.q, rotation_initial)
    if f_r_object is None:
        f_r_object = np.concatenate(
            [
                np.einsum("nji,nj->ni", R_a, log.f_r[:, :3]),
                np.einsum("nji,nj->ni", R_a, log.f_r[:, 3:]),
            ],
            axis=1,
        )
    theta_q = theta_q_indices(system)
    if theta_q is None:
        theta = np.array([joint_angles(system, q) for q in log.q])
    else:
        theta = log.q[:, theta_q]
    return ExperimentResult(
        law,
        t,
        log.z,
        log.h,
        f_r_object,
        log.q[:, fm.e_idx_q] - fm.e_rest,
        report,
        log.closure,
        reference_columns(z_d, desired.h, rotation_initial),
        log.command,
        theta,
        log.theta_dot,
        theta_names(system),
        np.asarray(limit_violations(system.model, log.q, bounds=_theta_bounds(system)), dtype=int),
        log.q,
        z_d.copy(),
        law_log,
        log.torque,
        log.rest,
    )


def _theta_bounds(system) -> tuple:
    """:func:`~flexarm.joints.bounded_joints` of the actuated joints, once per system and limits."""

    def bounds():
        out = bounded_joints(system.model, system.fmodel.theta_idx_v)
        for arr in out:
            arr.flags.writeable = False
        return out

    return system_memo(system, ("theta_bounds", *limits_key(system.model)), bounds)


def report_columns(system, t, z, h, rotation_object_to_world, q, rotation_initial) -> np.ndarray:
    """The :data:`CSV_COLUMNS` of a run from its record, all samples at once, ``(n, 15)``.

    Positions and the yaw are in the object's initial frame :math:`R_a(0)`
    (``rotation_initial``); the internal force/moment are the task forces'
    components, the deflections :meth:`~flexarm.model.FlexibleModel.tip_deflections`.

    Args:
        system: The cooperative system.
        t: Sample times ``(n,)`` [s].
        z: Task positions ``(n, 12)`` [m, rad].
        h: Task forces ``(n, 12)`` [N, N m].
        rotation_object_to_world: :math:`R_a` per sample ``(n, 3, 3)``.
        q: Configurations ``(n, nq)`` [rad, m].
        rotation_initial: :math:`R_a(0)` ``(3, 3)``.
    """
    R0 = rotation_initial
    p_rep = z[:, :3] @ R0  # R0^T p per sample
    gamma = rotation_vectors(np.einsum("ji,njk->nik", R0, rotation_object_to_world))[:, 2]
    tip = system.fmodel.tip_deflection_rows(q)
    return np.column_stack([t, p_rep[:, 0], p_rep[:, 1], gamma, h[:, [6, 7, 11]], tip])


def reference_columns(positions_desired, h_desired, rotation_initial) -> np.ndarray:
    """Desired ``y_a`` [m], ``F_rx`` [N] and ``N_rz`` [N m] per sample, ``(n, 3)``.

    Args:
        positions_desired: Desired object positions, world ``(n, 3)`` [m].
        h_desired: :math:`h_d` ``(12,)`` [N, N m].
        rotation_initial: :math:`R_a(0)` ``(3, 3)``.
    """
    n = len(positions_desired)
    return np.column_stack(
        [
            positions_desired @ rotation_initial[:, 1],
            np.full(n, h_desired[6]),
            np.full(n, h_desired[11]),
        ]
    )


def joint_columns(result: ExperimentResult) -> tuple[str, ...]:
    """Names of the optional joint columns of :func:`write_csv` (``joints=True``).

    ``theta_<joint>`` [rad], ``theta_dot_<joint>`` [rad/s] and
    ``theta_dot_c_<joint>`` (the velocity command) [rad/s], in that order,
    each over the actuated joints in ``theta_idx_v`` order.
    """
    names = result.joint_names or tuple(f"{k + 1}" for k in range(result.command.shape[1]))
    return tuple(f"{kind}_{n}" for kind in ("theta", "theta_dot", "theta_dot_c") for n in names)


def write_csv(result: ExperimentResult, path: str | Path, joints: bool = False) -> None:
    """Write the :data:`CSV_COLUMNS` of a run (SI units) to ``path``.

    Args:
        result: The run.
        path: The CSV file.
        joints: Append the joint trajectories, :func:`joint_columns` (θ, θ̇ and
            the command per actuated joint). The default columns are unchanged.
    """
    if result.report.shape[1] != len(CSV_COLUMNS):
        raise InvalidInputError(
            "result", result.report.shape, f"{len(CSV_COLUMNS)} columns (an ADAM-like pair)"
        )
    header = CSV_COLUMNS
    table = result.report
    if joints:
        if result.theta is None or result.theta_dot is None:
            raise InvalidInputError("result", "no theta", "a result with joint trajectories")
        header = CSV_COLUMNS + joint_columns(result)
        table = np.hstack([result.report, result.theta, result.theta_dot, result.command])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in table:
            w.writerow([repr(float(x)) for x in row])
