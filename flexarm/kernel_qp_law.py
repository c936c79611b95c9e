"""The QP law compiled in the kernel: its setup as arrays, its run, its settling.

:class:`CompiledQPLaw` runs the control samples of the scenario's loop with the QP
law (``flexarm.control.laws.qp_law.QPHybridController``: the pseudo-inverse hybrid
law's command :math:`c` of eqs. 27-29 with its velocity feed-forward and posture
task, the box of its limits, the box QP

.. math::

    \\min_x \\tfrac12 (x - c)^T H (x - c), \\qquad
    H = J^T W^2 J + w\\sigma_1^2 (I - V_r V_r^T), \\qquad l \\le x \\le u,

through ProxSuite's C++ dense API with the Python law's settings and warm start, the
re-timing look-ahead, gravity compensation and the inertia feed-forward toward the
QP's predicted next command) inside :class:`~flexarm.kernel.StepKernel`, one C++
call for all the samples, and the rest start before ``t = 0`` in another
(``kernel/src/qp_law.hpp``). ``flexarm.control`` decides when a run may take it
(:mod:`flexarm.control.scenario.compiled_qp`); this module only knows arrays.

**To rounding, not bit for bit.** The compiled law forms its products with Eigen
(the Python law with NumPy's BLAS), takes its own SVDs of the predicted Jacobian and
of each arm's posture Jacobian (Eigen's Jacobi SVD against LAPACK's), its own
Cholesky factor in the look-ahead, and ProxSuite stops each warm-started QP anywhere
within ``eps_abs``. The last dominates: the tolerance (``tests/test_kernel_qp_law.py``)
is, per CSV column, twice the change of the Python run when ``eps_abs`` is tightened
tenfold (how far a run moves when its QPs stop elsewhere within their tolerance),
plus ``1e-9`` of the column's scale for the roundings; the log's active bounds are
equal wherever two such Python runs agree. Measured on ``panda_limits`` and
``panda_limits_fast``: at most 1.0e-7 N of 10-22 N of internal force, 1e-11 m of
object position, 3e-9 rad/s of command; every active bound equal.
``FLEXARM_COMPILED_LAW=0`` (:data:`~flexarm.kernel_law.LAW_ENV`) turns it off.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .exceptions import InvalidInputError, SingularityError, SolverError
from .kernel_law import law_enabled
from .kernel_path import _ext
from .kernel_record import _model_bytes

__all__ = ["LOG_WIDTH", "CompiledQPLaw", "HeldInputs", "compiled_qp_law", "model_setup"]

#: Columns of the per-sample log the run writes (``qp_law.LOG_COLUMNS``' order).
LOG_WIDTH = 8


class HeldInputs(NamedTuple):
    """What the loop holds into the next period.

    Attributes:
        command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
        feedforward: The law's feed-forward torque ``(n_theta,)`` [N m] or ``None``.
        tau_period: The torque over the period (sample torque + feed-forward) [N m] or ``None``.
    """

    command: np.ndarray
    feedforward: np.ndarray | None
    tau_period: np.ndarray | None


def model_setup(system) -> dict:
    """The kinematic part of the setup: the model's bytes, the object frames, the joints."""
    return {
        "model": _model_bytes(system.model),
        "object_frames": [int(a.object_frame) for a in system.arms],
        "theta_idx_v": [int(i) for i in system.fmodel.theta_idx_v],
    }


class CompiledQPLaw:
    """One run's compiled QP law (module docstring); made by :func:`compiled_qp_law`.

    Attributes:
        law_seconds: Wall time in the law's command over the samples ``k >= 0`` [s].
        rest_seconds: The same over the settling samples before ``t = 0`` [s].
        samples: Samples ``k >= 0`` run.
    """

    def __init__(self, handle, n_theta: int):
        self._handle = handle
        self.n_theta = n_theta
        self.law_seconds = self.rest_seconds = 0.0
        self.samples = 0

    @property
    def xi(self) -> np.ndarray:
        """:math:`\\xi`, the integrated force error ``(12,)`` [N s, N m s]."""
        return self._handle.xi

    @property
    def retimer_state(self) -> tuple | None:
        """``(tau, rate, rate_dot, last_target)`` of the re-timing, or ``None`` without one."""
        return self._handle.retimer_state

    def run(self, kernel, rec, samples, desired, outputs, held: HeldInputs) -> HeldInputs:
        """Control samples ``samples = (begin, end, first_steps, n_sub)`` on ``kernel``.

        Args:
            kernel: The run's :class:`~flexarm.kernel.StepKernel`.
            rec: Its :class:`~flexarm.kernel.SampleRecord` (row ``k``: sample ``k``).
            samples: ``(begin, end, first_steps, n_sub)``.
            desired: ``(z_d, zdot_d, h_d)``: ``(rows, 12)`` C-ordered [m, rad], [m/s, rad/s]
                and ``(12,)`` [N, N m].
            outputs: ``(commands, torques, log)``: ``(rows, n_theta)``, ``(rows, n_theta)``
                and ``(rows, LOG_WIDTH)`` C-ordered, row ``k`` written [rad/s], [N m].
            held: The inputs held into sample ``begin``.

        Returns:
            The inputs held after the last sample.
        """
        begin, end, first_steps, n_sub = samples
        z_d, zdot_d, h_d = desired
        commands, torques, log = outputs
        out = self._call(kernel, rec, begin, end, first_steps, n_sub, z_d, zdot_d, h_d,
                         commands, torques, log, held, 0, 0.0)  # fmt: skip
        return HeldInputs(*out[:3])

    def settle(self, kernel, scratch, z_rest, n_sub: int, rest: tuple, held: HeldInputs):
        """The rest start before ``t = 0`` (``rest.settle``'s loop), law and plant compiled.

        Args:
            kernel: The run's kernel.
            scratch: A one-row :class:`~flexarm.kernel.SampleRecord` for the settling samples.
            z_rest: :math:`z_d` held while settling ``(12,)`` [m, rad].
            n_sub: Physics steps per control period.
            rest: ``(max_periods, tolerance [rad/s, m/s])``.
            held: The inputs held into the first settling sample.

        Returns:
            ``(held, periods, v_max)``: the inputs held after settling, the periods run and
            the largest velocity at the end [rad/s, m/s].
        """
        max_periods, tolerance = rest
        empty = np.zeros((0, 0))
        z = np.ascontiguousarray(z_rest, dtype=float)
        out = self._call(kernel, scratch, -1, 0, 0, n_sub, z, empty, np.zeros(12), empty, empty,
                         empty, held, int(max_periods), float(tolerance))  # fmt: skip
        return HeldInputs(*out[:3]), int(out[3]), float(out[4])

    def _call(self, kernel, rec, begin, end, first_steps, n_sub, z_d, zdot_d, h_d, commands,
              torques, log, held, max_periods, tolerance):  # fmt: skip
        try:
            out = self._handle.run(
                kernel._k, rec.handle, begin, end, first_steps, n_sub, z_d, zdot_d,
                np.asarray(h_d, dtype=float), commands, torques, log,
                np.asarray(held.command, dtype=float), held.feedforward, held.tau_period,
                max_periods, tolerance,
            )  # fmt: skip
        except _ext.KernelSingularError as exc:
            raise SingularityError(str(exc)) from None
        except _ext.KernelSolverError as exc:
            raise SolverError(str(exc)) from None
        except (_ext.KernelInputError, TypeError) as exc:
            raise InvalidInputError("run_qp", (begin, end), str(exc)) from None
        if begin < 0:
            self.rest_seconds += float(out[5])
        else:
            self.law_seconds += float(out[5])
            self.samples += end - begin
        return out


def compiled_qp_law(setup: dict, n_theta: int) -> CompiledQPLaw | None:
    """The QP law in the kernel, or ``None`` (no kernel, or :data:`~flexarm.kernel_law.LAW_ENV` off).

    Args:
        setup: Every constant of the law by name (``kernel/bindings.cpp``'s ``make_qp_law``
            reads them): gains ``(12,)``, ``servo_gain`` :math:`\\Lambda` [N m s/rad], the
            limits as ``(kind, a, b, gain)``, the terms' flags and data, the re-timing's,
            :func:`model_setup`'s keys.
        n_theta: Number of actuated joints.

    Raises:
        InvalidInputError: a setup of the wrong sizes (the kernel's message).
    """
    if _ext is None or not law_enabled() or not hasattr(_ext, "QPLaw"):
        return None
    try:
        handle = _ext.QPLaw(setup)
    except (_ext.KernelInputError, TypeError, RuntimeError) as exc:
        raise InvalidInputError("qp_law setup", sorted(setup), str(exc)) from None
    return CompiledQPLaw(handle, n_theta)
