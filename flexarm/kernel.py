"""The compiled physics step: :class:`StepKernel`, a C++ twin of the Python path.

``flexarm._kernel`` (built from ``kernel/`` by ``pip install``) runs, on
Pinocchio's and ProxSuite's C++ libraries, exactly the scheme of
:class:`flexarm.integrator.SemiImplicitEuler` for a whole control period of
``n`` steps,

.. math::

    (M + \\Delta t\\,D + [\\Delta t^2 K])\\,v^+ + A^T \\mu = M v + \\Delta t\\,(L\\tau
    + L\\Lambda\\dot\\theta_c - K(e - e_0) - h - g), \\qquad
    A v^+ = -\\beta\\,c(q)/\\Delta t, \\qquad q^+ = q \\oplus \\Delta t\\,v^+

(:math:`D` the structural damping :math:`C` and the servo gains :math:`\\Lambda`
of eq. 24, implicit; :math:`\\Delta t^2 K` only with ``implicit_springs``; the
full deflection blocks of ``fm.K`` and ``fm.C``), with the KKT solve of
:class:`flexarm.kkt.KKTSolver` (zero rows dropped, pivoted-Cholesky rank check,
eigen-basis reduction, one warm-started ProxSuite dense QP per size). It also
solves the wrist sensors' closed-chain forward dynamics (eqs. 20-22 and the
hand wrenches of :func:`flexarm.dynamics.hand_wrenches`) with a second,
independently warm-started solver, as the scenario does in Python.

Which path runs (the kernel or the Python reference) is decided by
:mod:`flexarm.kernel_path`; its names are re-exported here.

The model reaches C++ by Pinocchio's own serialization (the exact binary
archive of ``model.saveToBinary``), never by parsing the URDF there.

**Recording a run.** :meth:`StepKernel.sample_record` binds a run's record
arrays (:class:`SampleRecord`) once; :meth:`StepKernel.record` then advances a
control period and writes the next sample (servo torque, wrist sensors, task
vectors, :math:`J_{D\\theta}` and its SVD, state) straight into them, in one
call and without copies. This is how the scenario's loop runs on the kernel.

**Decisions.** The eigen-basis fallback of rank-deficient rows uses Eigen's
``SelfAdjointEigenSolver`` instead of LAPACK's ``dsyevd``: a different but
equivalent basis (the multiplier is the same minimum-norm one, up to the
solver tolerance). The kernel is compiled without ``-march`` (SSE2) and with
ProxSuite's portable code path, like the ProxSuite build flexarm loads in
Python, so both paths are reproducible run after run; they agree to rounding
(~1e-15 per step), not bit for bit (NumPy's BLAS and Eigen sum differently).
"""

from __future__ import annotations

import os

import numpy as np

from .cooperative import CooperativeSystem
from .exceptions import InvalidInputError, SolverError
from .input_checks import as_finite_vector, check_positive
from .kernel_path import (
    AVAILABLE,
    KERNEL_ENV,
    UNAVAILABLE_REASON,
    KernelUnavailableError,
    KernelUnavailableWarning,
    _ext,
    unsupported,
    use_kernel,
)
from .kernel_record import STEP_SOLVERS, Period, SampleRecord, Sensors, _kernel_args
from .step_springs import spring_treatment

#: The tree step's wrist-sensor solves, and the variable that picks one (default proxsuite).
SENSOR_SOLVERS = ("proxsuite", "tree")
SENSOR_ENV = "FLEXARM_SENSOR_SOLVER"

__all__ = [
    "AVAILABLE",
    "KERNEL_ENV",
    "SENSOR_ENV",
    "SENSOR_SOLVERS",
    "STEP_SOLVERS",
    "UNAVAILABLE_REASON",
    "KernelUnavailableError",
    "KernelUnavailableWarning",
    "Period",
    "SampleRecord",
    "Sensors",
    "StepKernel",
    "unsupported",
    "use_kernel",
]


class StepKernel:
    """The compiled step of a cooperative system (see the module docstring).

    Args:
        system: Any :class:`~flexarm.cooperative.CooperativeSystem`.
        dt: Physics step [s].
        beta: Loop-closure gain [-].
        damping: Structural damping (implicit).
        implicit_springs: Add :math:`\\Delta t^2 K` to the step matrix; ``None``
            (default) follows the model as :class:`~flexarm.integrator.SemiImplicitEuler`
            does (implicit when :math:`\\omega_{max}\\Delta t > 1`); ``False`` with a
            step beyond the explicit limit is refused, naming it
            (:func:`~flexarm.step_springs.spring_treatment`).
        eps_abs: ProxSuite absolute tolerance (as :class:`~flexarm.kkt.KKTSolver`).
        rank_tol: Relative rank tolerance of the constraint rows.
        max_iter: ProxSuite iteration limit.
        step_solver: ``"tree"`` (default): the step's KKT system solved directly, the
            step matrix factorised on the kinematic tree (cost linear in ``nv``);
            ``"proxsuite"``: the earlier step, the dense step matrix and ProxSuite's
            QP to ``eps_abs`` (results differ by that tolerance, ``docs/kernel.md``).
        sensor_solver: The tree step's wrist-sensor solve: ``"proxsuite"`` as
            :func:`flexarm.dynamics.forward_dynamics` (dense M, ProxSuite); ``"tree"`` on
            the step's forward pass (M factorised on the tree, exact to rounding: differs
            by ProxSuite's tolerance, ``docs/kernel.md``); ``None``: :data:`SENSOR_ENV`.
        spring_frequency: :func:`~flexarm.step_springs.highest_spring_frequency` if
            known (an integrator's ``omega_max``), not computed again [rad/s].
        q: The configuration it starts at, at rest [rad, m] (default ``system.q0``).

    Raises:
        KernelUnavailableError: the extension is not usable here (or the tree step
            cannot take the system's couplings: couplings across branches).
        InvalidInputError: a non-positive ``dt`` and the like.
    """

    def __init__(
        self,
        system: CooperativeSystem,
        dt: float,
        beta: float = 0.2,
        damping: bool = True,
        implicit_springs: bool | None = None,
        eps_abs: float = 1e-10,
        rank_tol: float = 1e-7,
        max_iter: int = 1000,
        step_solver: str = "tree",
        sensor_solver: str | None = None,
        spring_frequency: float | None = None,
        q=None,
    ):
        if not AVAILABLE:
            raise KernelUnavailableError(
                f"the compiled kernel is unavailable: {UNAVAILABLE_REASON}"
            )
        if not isinstance(system, CooperativeSystem):
            raise InvalidInputError("system", system, "a CooperativeSystem")
        why = unsupported(system)
        if why:
            raise KernelUnavailableError(f"the compiled kernel cannot run this system: {why}")
        self.system = system
        self.dt = check_positive("dt", dt)
        self.beta = check_positive("beta", beta, allow_zero=True)
        if spring_frequency is not None:
            spring_frequency = check_positive("spring_frequency", spring_frequency, allow_zero=True)
        implicit_springs = spring_treatment(system, self.dt, implicit_springs, spring_frequency)[0]
        if step_solver not in STEP_SOLVERS:
            raise InvalidInputError("step_solver", step_solver, f"one of {STEP_SOLVERS}")
        self.step_solver = step_solver
        self.sensor_solver = _sensor_solver(sensor_solver)
        fm = system.fmodel
        self._theta = fm.theta_idx_v
        self._n_theta = fm.n_theta
        self._sel = system.constrained_idx
        self._none = np.zeros(0)
        args = _kernel_args(
            system,
            (self.dt, self.beta, bool(damping), bool(implicit_springs)),
            (
                check_positive("eps_abs", eps_abs),
                check_positive("rank_tol", rank_tol),
                int(check_positive("max_iter", max_iter)),
            ),
            step_solver,
        )
        try:
            self._k = _ext.StepKernel(**args)
        except _ext.KernelInputError as exc:
            raise KernelUnavailableError(
                f"the compiled kernel cannot run this system: {exc} (step_solver='proxsuite' "
                "or the Python path can)"
            ) from None
        self._k.set_tree_sensors(self.sensor_solver == "tree")
        self.set_state(system.q0 if q is None else q, np.zeros(system.nv))

    # ------------------------------------------------------------------ state
    def set_state(self, q, v) -> None:
        """Set ``(q, v)`` (validated) and run the Pinocchio passes."""
        fm = self.system.fmodel
        self._k.set_state(fm.check_q(q), fm.check_v(v))

    @property
    def q(self) -> np.ndarray:
        """Configuration [rad, m] (a copy)."""
        return self._k.q

    @property
    def v(self) -> np.ndarray:
        """Velocity [rad/s, m/s] (a copy)."""
        return self._k.v

    def closure_error(self) -> np.ndarray:
        """Closure error :math:`c(q)` of the current state, six directions [m, rad]."""
        return self._k.closure_error()

    # ------------------------------------------------------------------ steps
    def _theta_vector(self, name, value) -> np.ndarray:
        if value is None:
            return self._none
        return as_finite_vector(name, value, self._n_theta)

    def advance(
        self, n: int, tau=None, servo_gain=None, velocity_command=None, check: bool = True
    ) -> Period:
        """Advance ``n`` steps with the inputs held (one control period).

        Args:
            n: Number of physics steps.
            tau: Feed-forward joint torques ``(n_theta,)`` [N m] (default none).
            servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)``
                [N m s/rad], implicit (default none).
            velocity_command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
            check: Validate the inputs (inner loops that built them pass ``False``;
                the C++ side still checks the sizes).

        Raises:
            SolverError: ProxSuite did not reach its tolerance.
        """
        if check:
            if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
                raise InvalidInputError("n", n, "a whole number of steps >= 0")
            servo_gain = self._theta_vector("servo_gain", servo_gain)
            velocity_command = self._theta_vector("velocity_command", velocity_command)
            tau = self._theta_vector("tau", tau)
        none = self._none
        gain = none if servo_gain is None else servo_gain
        cmd = none if velocity_command is None or not gain.size else velocity_command
        try:
            c_max, c_last, impulse, iters = self._k.advance(
                n, none if tau is None else tau, gain, cmd
            )
        except _ext.KernelSolverError as exc:
            raise SolverError(f"{exc} ({_period_inputs(tau, gain, cmd)})") from None
        except (_ext.KernelInputError, TypeError) as exc:
            raise InvalidInputError("advance", (n, tau, servo_gain), str(exc)) from None
        f_r = np.zeros(6)
        f_r[self._sel] = impulse / self.dt
        return Period(c_max, c_last, impulse, f_r, iters)

    def advance_closure(self, n: int, tau, servo_gain, velocity_command) -> float:
        """:meth:`advance` for inner loops: inputs not validated, returns ``closure_max`` only.

        The same steps as ``advance(n, tau, servo_gain, velocity_command,
        check=False)``, without building the :class:`Period` (the scenario's
        loop reads only the largest closure error of the period [m, rad]).

        Raises:
            SolverError: ProxSuite did not reach its tolerance.
        """
        none = self._none
        gain = none if servo_gain is None else servo_gain
        cmd = none if velocity_command is None or not gain.size else velocity_command
        try:
            return self._k.advance(n, none if tau is None else tau, gain, cmd)[0]
        except _ext.KernelSolverError as exc:
            raise SolverError(f"{exc} ({_period_inputs(tau, gain, cmd)})") from None
        except (_ext.KernelInputError, TypeError) as exc:
            raise InvalidInputError("advance", (n, tau, servo_gain), str(exc)) from None

    def sense(self, tau) -> Sensors:
        """Closed-chain forward dynamics at the current state (the wrist sensors).

        Args:
            tau: Joint torques ``(n_theta,)`` [N m].
        """
        try:
            return Sensors(*self._k.sense(as_finite_vector("tau", tau, self._n_theta)))
        except _ext.KernelSolverError as exc:
            raise SolverError(str(exc)) from None

    def sample_record(self, n_samples: int, servo_gain) -> SampleRecord:
        """Record arrays for ``n_samples`` control samples with the servo gains held.

        Args:
            n_samples: Number of samples (rows).
            servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        """
        if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer):
            raise InvalidInputError("n_samples", n_samples, "a whole number >= 1")
        if n_samples < 1:
            raise InvalidInputError("n_samples", n_samples, "a whole number >= 1")
        gain = as_finite_vector("servo_gain", servo_gain, self._n_theta)
        n, nt, nq = int(n_samples), self._n_theta, self.system.nq
        r = min(12, nt)
        arrays = (
            np.zeros((n, 12)),
            np.zeros((n, 12)),
            np.zeros((n, 3, 3)),
            np.zeros((n, 6)),
            np.zeros((n, nq)),
            np.zeros((n, nt)),
            np.zeros((n, nt)),
            np.zeros(n),
            np.zeros((12, nt), order="F"),
            np.zeros((12, r), order="F"),
            np.zeros(r),
            np.zeros((r, nt), order="F"),
        )
        handle = self._k.sample_record(*arrays, gain)
        # C++ writes each R_a column-major: the (n, 3, 3) view of blocks in that
        # layout (NumPy's BLAS rounds by layout; the law always had it so).
        rotation = arrays[2].transpose(0, 2, 1)
        return SampleRecord(*arrays[:2], rotation, *arrays[3:9], arrays[9:], handle)

    def record(
        self,
        rec: SampleRecord,
        k: int,
        n: int,
        velocity_command,
        tau=None,
        tau_ff=None,
        closure: float = 0.0,
    ) -> float:
        """Advance ``n`` steps (a control period), then record control sample ``k``.

        The period holds ``velocity_command`` with the record's servo gains and
        the feed-forward ``tau`` (as :meth:`advance`); the sample is then taken
        with the servo torque :math:`\\Lambda(\\dot\\theta_c - \\dot\\theta)`
        ``+ tau_ff`` at the new state, as the scenario's loop does. Inputs are
        not validated (the loop builds them; the C++ side checks sizes).

        Args:
            rec: From :meth:`sample_record`.
            k: Sample index (row).
            n: Steps before the sample (0: sample the current state).
            velocity_command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
            tau: Feed-forward torque over the period ``(n_theta,)`` [N m] or ``None``.
            tau_ff: Feed-forward torque added at the sample ``(n_theta,)`` [N m] or ``None``.
            closure: Recorded as the closure error when ``n == 0`` [m, rad].

        Returns:
            The largest closure error of the period (``closure`` if ``n == 0``) [m, rad].

        Raises:
            SolverError: ProxSuite did not reach its tolerance.
        """
        none = self._none
        tau, tau_ff = none if tau is None else tau, none if tau_ff is None else tau_ff
        try:
            return self._k.record(rec.handle, k, n, velocity_command, tau, tau_ff, closure)
        except _ext.KernelSolverError as exc:
            raise SolverError(str(exc)) from None
        except (_ext.KernelInputError, TypeError) as exc:
            raise InvalidInputError("record", (k, n), str(exc)) from None

    def task_sample(self, tau) -> tuple:
        """Wrist sensors with ``tau``, then the hybrid controller's task vectors.

        The compiled twin of :func:`flexarm.dynamics.forward_dynamics` followed by
        :meth:`flexarm.control.SymmetricHybridController.measure` and
        ``task_jacobian`` (inputs not validated: the scenario's loop builds them).

        Args:
            tau: Joint torques held since the last sample ``(n_theta,)`` [N m].

        Returns:
            ``(z, h, R_a, J_Dtheta, f_r, q, (U, s, Vt))``: task position ``(12,)``
            [m, rad] and force ``(12,)`` [N, N m] vectors (internal parts in the
            object frame), :math:`R_a`, :math:`J_{D\\theta}` ``(12, n_theta)``
            (eq. 30), the solver's internal force (world-aligned), the
            configuration, and the thin SVD of :math:`J_{D\\theta}` (Eigen's;
            the same factors as NumPy's up to rounding and signs).

        Raises:
            SolverError: ProxSuite did not reach its tolerance.
        """
        try:
            return self._k.task_sample(tau)
        except _ext.KernelSolverError as exc:
            raise SolverError(str(exc)) from None


def _sensor_solver(name: str | None) -> str:
    """``sensor_solver`` checked; ``None``: :data:`SENSOR_ENV`'s value, else ``"proxsuite"``."""
    field = "sensor_solver" if name is not None else SENSOR_ENV
    name = name if name is not None else os.environ.get(SENSOR_ENV) or "proxsuite"
    if name not in SENSOR_SOLVERS:
        raise InvalidInputError(field, name, f"one of {SENSOR_SOLVERS}")
    return name


def _period_inputs(tau, gain, cmd) -> str:
    """``period inputs: largest |tau| = ..., ...`` of a failed period (its error message)."""
    sizes = ", ".join(
        f"|{k}| = {np.max(np.abs(x), initial=0.0):.3g}"
        for k, x in (("tau", tau), ("servo_gain", gain), ("velocity_command", cmd))
        if x is not None and np.size(x)
    )
    return f"period inputs: largest {sizes or 'none'}"
