"""Fixed-step time integration of the closed chain with loop-closure stabilisation.

Two integrators:

* :class:`SemiImplicitEuler` (the default for control): a velocity-level step
  with the stiff terms implicit,

  .. math::

      (M + \\Delta t\\,D)\\,v^+ + A^T \\mu = M v + \\Delta t\\,(L\\tau + L\\Lambda\\dot\\theta_c
      - Kq - h - g), \\qquad A v^+ = -\\beta\\,c(q)/\\Delta t,

  :math:`q^+ = q \\oplus \\Delta t\\,v^+`, where :math:`D` holds the structural
  damping and the velocity-servo gains :math:`\\Lambda` of eq. (24), treated
  implicitly because they are stiff on light joints; springs are symplectic.
  :math:`\\mu = \\Delta t\\, f_r` is the constraint impulse. URDF joint
  damping and Coulomb friction (:mod:`flexarm.joint_dynamics`) join
  :math:`D` linearised about :math:`v` (the friction slope
  :math:`c + F_c/v_b\\,\\mathrm{sech}^2`), so a narrow friction band is stable. Springs too stiff
  for the step (the finer link models: a ``precise`` link's torsion modes
  reach kilohertz) are made implicit too, :math:`\\Delta t^2 K` joining
  :math:`M + \\Delta t D` (backward Euler on :math:`Ke`, unconditionally
  stable; it adds a numerical damping ratio of about :math:`\\omega\\Delta t/2`
  to a mode of frequency :math:`\\omega`). By default this happens only when
  :math:`\\omega_{max}\\Delta t > 1`, half the explicit limit, so the paper
  model's steps stay exactly as they were.
* :class:`RK4`: classical Runge-Kutta on the acceleration-level dynamics
  (eqs. 19-22) followed by a projection of :math:`q` onto :math:`c(q) = 0`
  (Gauss-Newton) and of :math:`v` onto :math:`A v = 0` (mass-weighted), for
  accuracy and energy studies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .constraint import grasp_constraint
from .cooperative import CooperativeSystem
from .dynamics import forward_dynamics
from .exceptions import ConvergenceError, InvalidInputError, SolverError
from .input_checks import as_finite_vector, check_positive
from .kkt import KKTSolver, KKTSystem, SchurKKTSolver
from .python_step import DirectStep
from .state import SystemState
from .step_io import StepPeriod, check_step_count, check_step_inputs, step_drivers
from .step_springs import (
    check_step,
    highest_spring_frequency,
    implicit_spring_terms,
    spring_treatment,
)

#: Pinocchio joints whose configuration is their coordinate (``integrate`` adds).
_VECTOR_JOINTS = frozenset(f"JointModel{a}{x}" for a in "RP" for x in "XYZ") | {
    "JointModelRevoluteUnaligned",
    "JointModelPrismaticUnaligned",
}

__all__ = [
    "RK4",
    "SemiImplicitEuler",
    "StepPeriod",
    "highest_spring_frequency",
    "implicit_spring_terms",
    "project_to_constraint",
]


class SemiImplicitEuler:
    """Velocity-level semi-implicit Euler step (see the module docstring).

    Args:
        system: The cooperative system.
        dt: Step [s].
        beta: Loop-closure gain [-], :math:`A v^+ = -\\beta c / \\Delta t`.
        damping: Include structural damping (implicit).
        solver: ``None`` (default): the step's KKT system solved directly for the
            velocity change :math:`\\Delta v = v^+ - v`, on Pinocchio's kinematic tree
            (:class:`~flexarm.python_step.DirectStep`; :meth:`step_system` built and
            solved by :class:`~flexarm.kkt.SchurKKTSolver`, Cholesky of the step matrix and
            Schur complement of the rows, is its reference and its fallback; the
            compiled kernel's default step, ``step_solver="tree"``, solves the same system). A
            :class:`~flexarm.kkt.KKTSolver`: the earlier step, :math:`v^+` from
            ProxSuite's QP to its tolerance (the kernel's ``step_solver="proxsuite"``).
        implicit_springs: Treat the springs implicitly (adds :math:`\\Delta t^2 K`
            to the step matrix). ``None`` (default): only when the stiffest
            spring mode has :math:`\\omega_{max}\\Delta t > 1`. ``False`` with a
            step beyond the explicit limit :math:`2/\\omega_{max}` is refused.

    Raises:
        InvalidInputError: ``implicit_springs=False`` and ``dt`` above the largest
            stable step (the message gives it).
    """

    def __init__(
        self,
        system,
        dt: float,
        beta: float = 0.2,
        damping: bool = True,
        solver=None,
        implicit_springs: bool | None = None,
    ):
        if not isinstance(system, CooperativeSystem):
            raise InvalidInputError("system", system, "a CooperativeSystem")
        self.system = system
        self.dt = check_positive("dt", dt)
        self.beta = check_positive("beta", beta, allow_zero=True)
        fm = system.fmodel
        self.implicit_springs, self.omega_max = spring_treatment(system, self.dt, implicit_springs)
        self._d_struct, self._H_extra = implicit_spring_terms(
            fm, system.nv, self.dt, damping, self.implicit_springs
        )
        self.solver = SchurKKTSolver(residuals=False) if solver is None else solver
        self._increment = solver is None
        sel = system.constrained_idx
        self._select = None if sel.size == 6 else sel
        self.last_impulse = np.zeros(system.n_constraints)
        # Revolute and prismatic joints only: pin.integrate is q + dq, the same sums.
        self._vector_space = all(j.shortname() in _VECTOR_JOINTS for j in system.model.joints[1:])
        self._integrate = None if self._vector_space else self._q_next  # the direct step's
        self._diag = np.diag_indices(system.nv)
        self._direct = (
            DirectStep(system, self.dt, self.beta, self._d_struct, self._H_extra)
            if solver is None
            else None
        )

    def step(
        self, state: SystemState, tau=None, servo_gain=None, velocity_command=None, check=True
    ):
        """Advance ``state`` by one step in place.

        Args:
            state: Current state of this integrator's system; updated to the next step.
            tau: Feed-forward joint torques ``(n_theta,)`` [N m] (default 0).
            servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)``
                [N m s/rad], applied implicitly (default none).
            velocity_command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
            check: Validate the inputs (inner loops that made them pass ``False``).

        Returns:
            The internal force over the step, :math:`\\mu/\\Delta t` (6,) [N, N m].

        Raises:
            InvalidInputError: ``state`` of another system, a vector of the wrong
                shape or with NaN/inf, a negative servo gain, or a command
                without a gain.
        """
        if check:
            tau, servo_gain, velocity_command = check_step_inputs(
                self.system, state, tau, servo_gain, velocity_command
            )
        direct = self._direct  # _advance for one step, without its period's bookkeeping
        if direct is not None:
            out = direct.advance(
                state, 1, tau, servo_gain, velocity_command, self._integrate, False
            )
            if out.steps:
                self.last_impulse = out.impulse
                return out.f_r
        return self._reference_step(state, tau, servo_gain, velocity_command)

    def advance(
        self,
        state: SystemState,
        n: int,
        tau=None,
        servo_gain=None,
        velocity_command=None,
        check=True,
    ) -> StepPeriod:
        """Advance ``state`` by ``n`` steps in place with the inputs held (one control period).

        The same steps as ``n`` calls of :meth:`step`, bit for bit, in one loop (as
        :meth:`flexarm.kernel.StepKernel.advance`).

        Args:
            state: Current state of this integrator's system; updated in place.
            n: Number of steps.
            tau, servo_gain, velocity_command: As :meth:`step`, held over the period.
            check: Validate the inputs.

        Returns:
            :class:`StepPeriod`: the last step's internal force and impulse, the largest
            closure error after each step.

        Raises:
            InvalidInputError: As :meth:`step`; ``n`` not a whole number >= 0.
        """
        if check:
            check_step_count(n)
            tau, servo_gain, velocity_command = check_step_inputs(
                self.system, state, tau, servo_gain, velocity_command
            )
        return self._advance(state, int(n), tau, servo_gain, velocity_command, True)

    def _advance(self, state, n, tau, servo_gain, velocity_command, track) -> StepPeriod:
        """``n`` steps: the direct step's loop, the reference solve where it stops."""
        done, f_r, c_max = 0, None, 0.0
        direct = self._direct
        while done < n:
            if direct is not None:
                out = direct.advance(
                    state, n - done, tau, servo_gain, velocity_command, self._integrate, track
                )
                if out.steps:
                    done += out.steps
                    f_r, c_max = out.f_r, max(c_max, out.closure_max)
                    self.last_impulse = out.impulse
                if done == n:
                    break
            f_r = self._reference_step(state, tau, servo_gain, velocity_command)
            done += 1
            if track:
                c_max = max(c_max, float(np.abs(state.closure_error()).max()))
        return StepPeriod(np.zeros(6) if f_r is None else f_r, self.last_impulse, c_max)

    def _reference_step(self, state, tau, servo_gain, velocity_command):
        """One step by the reference system (:meth:`step_system`); returns :math:`f_r`."""
        v_next, impulse = self._reference_solve(state, tau, servo_gain, velocity_command)
        f_r = np.zeros(6)
        f_r[self.system.constrained_idx] = impulse / self.dt
        state.update(self._q_next(state.q, v_next * self.dt), v_next, check=False)
        self.last_impulse = impulse
        return f_r

    def _q_next(self, q, dq):
        """:math:`q \\oplus \\Delta q` (``q + dq`` where every joint is revolute or prismatic)."""
        return q + dq if self._vector_space else pin.integrate(self.system.model, q, dq)

    def _reference_solve(self, state, tau, servo_gain, velocity_command):
        """:math:`v^+` and :math:`\\mu` from :meth:`step_system` and the solver."""
        kkt = self.step_system(state, tau, servo_gain, velocity_command)
        try:
            sol = self.solver.solve(kkt, check=False)
        except SolverError as exc:
            raise SolverError(
                f"{exc} {step_drivers(state, tau, servo_gain, velocity_command)}"
            ) from exc
        return (state.v + sol.x if self._increment else sol.x), sol.multiplier

    def step_system(self, state, tau, servo_gain, velocity_command) -> KKTSystem:
        """The KKT system of one step (build, then solve: :meth:`step` solves it).

        With the direct solver (default) the unknowns are the velocity change
        :math:`\\Delta v = v^+ - v` and the impulse,

        .. math::

            \\begin{bmatrix} H & A^T \\\\ A & 0 \\end{bmatrix}
            \\begin{bmatrix} \\Delta v \\\\ \\mu \\end{bmatrix} =
            \\begin{bmatrix} \\Delta t f - (H - M) v \\\\ -\\beta c(q)/\\Delta t - A v
            \\end{bmatrix}, \\qquad H = M + \\Delta t D\\,[+\\Delta t^2 K];

        with a :class:`~flexarm.kkt.KKTSolver` they are :math:`v^+` and :math:`\\mu`, the
        right-hand side :math:`[M v + \\Delta t f;\\; -\\beta c(q)/\\Delta t]` (the same
        step). Inputs as :meth:`step` (not validated).
        """
        dt = self.dt
        d, f = self._step_terms(state, tau, servo_gain, velocity_command)
        H = state.M.copy()
        dd = dt * d
        H[self._diag] += dd
        if self._H_extra is not None:
            H += self._H_extra
        if not self._increment:
            con = grasp_constraint(state)
            return KKTSystem(H, -(state.M @ state.v + dt * f), con.A, (-self.beta / dt) * con.error)
        # The rows of grasp_constraint (eqs. 17-18) without its drift term.
        A = state.relative_jacobian()
        c = state.closure_error()
        if self._select is not None:
            A, c = A[self._select], c[self._select]
        v = state.v
        g = dd * v - dt * f  # -(dt f - (H - M) v)
        if self._H_extra is not None:
            g += self._H_extra @ v
        return KKTSystem(H, g, A, (-self.beta / dt) * c - A @ v)

    def _step_terms(self, state, tau, servo_gain, velocity_command):
        """The implicit diagonal ``d`` (servo, structural and joint damping, friction
        slope) [N m s/rad, N s/m] and the generalised force ``f`` of a step [N m, N]."""
        fm = self.system.fmodel
        th = fm.theta_idx_v
        d = self._d_struct.copy()
        f = -state.nle
        f[fm.e_idx_v] += fm.elastic_force(state.q[fm.e_idx_q] - fm.e_rest)
        if tau is not None:
            f[th] += tau
        if servo_gain is not None:
            d[th] += servo_gain
            if velocity_command is not None:
                f[th] += servo_gain * velocity_command
        jd = fm.joint_dynamics
        if jd is not None:  # URDF joint friction, linearised about v: implicit like the servo
            v_th = state.v[th]
            lin = jd.linearization(v_th)
            d[th] += lin.slope
            f[th] += lin.torque + lin.slope * v_th
        return d, f


def project_to_constraint(state: SystemState, tol: float = 1e-12, max_iter: int = 20) -> None:
    """Project ``state`` onto :math:`c(q) = 0` and :math:`A v = 0` in place.

    Positions by Gauss-Newton with the minimum-norm step
    :math:`\\delta q = -A^+ c`; velocities by the mass-weighted projection
    :math:`v \\leftarrow v - M^{-1}A^T(AM^{-1}A^T)^+ A v`.

    Raises:
        ConvergenceError: the closure error does not fall below ``tol``.
    """
    q, v = state.q, state.v
    for _ in range(max_iter):
        con = grasp_constraint(state)
        if np.max(np.abs(con.error), initial=0.0) < tol:
            break
        dq = -np.linalg.lstsq(con.A, con.error, rcond=1e-10)[0]
        q = pin.integrate(state.model, q, dq)
        state.update(q, v, check=False)
    else:
        raise ConvergenceError("projection onto the grasp constraint did not converge")
    con = grasp_constraint(state)
    M_inv_At = np.linalg.solve(state.M, con.A.T)
    G = con.A @ M_inv_At
    v = v - M_inv_At @ (np.linalg.pinv(G, rcond=1e-10, hermitian=True) @ (con.A @ v))
    state.update(q, v, check=False)


class RK4:
    """Classical Runge-Kutta step on eqs. (19)-(22) with projection.

    Args:
        system: The cooperative system.
        dt: Step [s].
        damping: Include structural damping.
        solver: KKT solver to reuse.

    Raises:
        InvalidInputError: ``dt`` above RK4's stability limit
            :math:`2\\sqrt2/\\omega_{max}` for the stiffest spring mode.
    """

    def __init__(self, system, dt: float, damping: bool = True, solver=None):
        self.system = system
        self.dt = check_positive("dt", dt)
        check_step(system, self.dt, "rk4", highest_spring_frequency(system))
        self.damping = damping
        self.solver = solver or KKTSolver()
        self._stage = SystemState(system)

    def step(self, state: SystemState, tau=None, check: bool = True):
        """Advance ``state`` by one step in place; returns :math:`f_r` at the start.

        Args:
            state: Current state of this integrator's system.
            tau: Joint torques ``(n_theta,)`` [N m] (default 0).
            check: Validate ``state`` and ``tau``.
        """
        system, dt = self.system, self.dt
        if check:
            if not isinstance(state, SystemState) or state.system is not system:
                raise InvalidInputError(
                    "state", type(state).__name__, "a SystemState of this system"
                )
            if tau is not None:
                tau = as_finite_vector("tau", tau, system.fmodel.n_theta)
        tau = np.zeros(system.fmodel.n_theta) if tau is None else tau
        model = system.model
        q0, v0 = state.q, state.v
        fd = forward_dynamics(state, tau, self.solver, self.damping, wrenches=False, check=False)
        k1v, k1a = v0, fd.ddq
        st = self._stage
        ks = []
        kv, ka = k1v, k1a
        for c in (0.5, 0.5, 1.0):
            vs = v0 + c * dt * ka
            st.update(pin.integrate(model, q0, c * dt * kv), vs, check=False)
            kv, ka = (
                vs,
                forward_dynamics(
                    st, tau, self.solver, self.damping, wrenches=False, check=False
                ).ddq,
            )
            ks.append((kv, ka))
        (k2v, k2a), (k3v, k3a), (k4v, k4a) = ks
        dq = dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        dv = dt / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)
        state.update(pin.integrate(model, q0, dq), v0 + dv, check=False)
        project_to_constraint(state)
        return fd.f_r
