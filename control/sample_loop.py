"""The control-sample loop of the section-6 scenario, on either physics path.

:func:`run_samples` runs the sampled loop of :func:`flexarm.control.run_experiment`:
at each control instant the wrist sensors (the closed-chain solve of eqs. 20-22
with the servo torque held since the last sample), the task vectors and the
hybrid law (eqs. 27-29), then one control period of physics with the new
velocity command held. It returns the raw record of the run, a
:class:`SampleLog`; :mod:`flexarm.control.scenario` derives the reported
columns from it, for both paths alike.

* **Compiled** (:class:`flexarm.kernel.StepKernel`): one C++ call per sample
  advances the period and writes the next sample (servo torque, sensors, task
  vectors, :math:`J_{D\\theta}` and its SVD, state) into the record arrays in
  place (:meth:`StepKernel.record`); only the law runs in Python, on views of
  those arrays. Its inputs are the ones the Python path gives it, bit for bit,
  so both paths share one implementation of the law.
* **Python**: :func:`flexarm.dynamics.forward_dynamics`,
  :meth:`SymmetricHybridController.update` and :class:`SemiImplicitEuler`.

The desired task vectors of every sample are made before the loop
(:meth:`QuinticTrajectory.positions`, the same values as ``position(t)``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexarm.cooperative import CooperativeSystem
from flexarm.dynamics import forward_dynamics
from flexarm.integrator import SemiImplicitEuler
from flexarm.kernel import StepKernel
from flexarm.kkt import KKTSolver
from flexarm.state import SystemState

from .hybrid import SymmetricHybridController, TaskMeasurement
from .trajectory import QuinticTrajectory

__all__ = ["DesiredTask", "SampleLog", "desired_task", "run_samples"]


class DesiredTask(NamedTuple):
    """Desired task vectors at every sample.

    Attributes:
        t: Sample times ``(n,)`` [s].
        z: :math:`z_d` ``(n, 12)``: the trajectory's position, the initial
            rotation vector, zero internal parts [m, rad].
        z_dot: :math:`\\dot z_d` ``(n, 12)`` [m/s, rad/s].
        h: :math:`h_d` ``(12,)``, held [N, N m].
    """

    t: np.ndarray
    z: np.ndarray
    z_dot: np.ndarray
    h: np.ndarray


class SampleLog(NamedTuple):
    """The raw record of a run, one row per control sample.

    Attributes:
        z: Measured task positions ``(n, 12)`` [m, rad].
        h: Measured task forces ``(n, 12)`` [N, N m].
        rotation_absolute: :math:`R_a` ``(n, 3, 3)``.
        f_r: Solver internal force, world-aligned ``(n, 6)`` [N, N m].
        q: Configurations ``(n, nq)`` [rad, m].
        theta_dot: Actuated joint rates ``(n, n_theta)`` [rad/s].
        closure: Largest closure error of the period before ``(n,)`` [m, rad].
        command: Velocity command computed at the sample ``(n, n_theta)`` [rad/s].
    """

    z: np.ndarray
    h: np.ndarray
    rotation_absolute: np.ndarray
    f_r: np.ndarray
    q: np.ndarray
    theta_dot: np.ndarray
    closure: np.ndarray
    command: np.ndarray


def desired_task(
    trajectory: QuinticTrajectory, rotvec0, h_desired, n_samples: int, control_period: float
) -> DesiredTask:
    """:math:`z_d, \\dot z_d` of ``n_samples`` samples ``k * control_period`` [s].

    Args:
        trajectory: The object's position reference [m].
        rotvec0: Held orientation, a rotation vector ``(3,)`` [rad].
        h_desired: :math:`h_d` ``(12,)`` [N, N m].
        n_samples: Number of samples.
        control_period: Sample time [s].
    """
    t = np.arange(n_samples) * control_period
    z = np.zeros((n_samples, 12))
    z[:, :3] = trajectory.positions(t)
    z[:, 3:6] = rotvec0
    z_dot = np.zeros((n_samples, 12))
    z_dot[:, :3] = trajectory.velocities(t)
    return DesiredTask(t, z, z_dot, np.asarray(h_desired, dtype=float))


def run_samples(
    system: CooperativeSystem,
    ctrl: SymmetricHybridController,
    desired: DesiredTask,
    q0,
    servo_gain,
    integrator: SemiImplicitEuler,
    n_sub: int,
    compiled: bool,
    progress_label: str | None = None,
) -> SampleLog:
    """Run the sampled loop from rest at ``q0`` (see the module docstring).

    Args:
        system: The cooperative system.
        ctrl: The hybrid controller.
        desired: From :func:`desired_task`.
        q0: Initial configuration (on the constraint) [rad, m].
        servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        integrator: The physics step (its ``dt``, ``beta`` and spring treatment).
        n_sub: Physics steps per control period.
        compiled: Run on :class:`~flexarm.kernel.StepKernel` (else Python).
        progress_label: Show a tqdm bar with this label (``None``: no bar).
    """
    n = desired.t.size
    iterator = range(n)
    if progress_label is not None:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc=progress_label, unit="sample")
    loop = _compiled_loop if compiled else _python_loop
    return loop(system, ctrl, desired, q0, servo_gain, integrator, n_sub, iterator)


def _compiled_loop(system, ctrl, desired, q0, gain, integ, n_sub, iterator) -> SampleLog:
    kern = StepKernel(system, integ.dt, integ.beta, implicit_springs=integ.implicit_springs)
    kern.set_state(q0, np.zeros(system.nv))
    n = desired.t.size
    rec = kern.sample_record(n, gain)
    command = np.zeros(system.fmodel.n_theta)
    commands = np.zeros((n, command.size))
    z_d, z_dot_d, h_d = desired.z, desired.z_dot, desired.h
    J, svd = rec.task_jacobian, rec.svd
    # The posture task (redundant arms) and gravity compensation read a SystemState
    # of the sample; then the period and the sample are two calls.
    aux = ctrl.posture is not None or ctrl.gravity_compensation
    aux_state = SystemState(system, q0) if aux else None
    tau_ff = None
    closure = 0.0
    for k in iterator:
        if aux:
            if k:
                closure = kern.advance_closure(n_sub, tau_ff, gain, command)
            aux_state.update(kern.q, kern.v, check=False)
            if ctrl.gravity_compensation:
                tau_ff = ctrl.feedforward_torque(aux_state)
            kern.record(rec, k, 0, command, None, tau_ff, closure)
        else:
            kern.record(rec, k, n_sub if k else 0, command)
        meas = TaskMeasurement(rec.z[k], rec.h[k], rec.rotation_absolute[k])
        out = ctrl.update_measured(
            meas, J, z_d[k], h_d, z_dot_d[k], check=False, task_svd=svd, state=aux_state
        )
        command = out.velocity_command
        commands[k] = command
    return SampleLog(
        rec.z, rec.h, rec.rotation_absolute, rec.f_r, rec.q, rec.theta_dot, rec.closure, commands
    )


def _python_loop(system, ctrl, desired, q0, gain, integ, n_sub, iterator) -> SampleLog:
    state = SystemState(system, q0)
    solver = KKTSolver()
    th = system.fmodel.theta_idx_v
    command = np.zeros(th.size)
    z_d, z_dot_d, h_d = desired.z, desired.z_dot, desired.h
    rows = {k: [] for k in SampleLog._fields}
    tau_ff = None
    closure = 0.0
    n = desired.t.size
    for k in iterator:
        # Wrist sensors: the closed-chain solve at the sample, servo torque held since the last one.
        tau = gain * (command - state.v[th])
        if ctrl.gravity_compensation:
            tau_ff = ctrl.feedforward_torque(state)
            tau = tau + tau_ff
        fd = forward_dynamics(state, tau, solver)
        out = ctrl.update(state, fd.f_h, desired.t[k], z_d[k], h_d, z_dot_d[k])
        meas = out.measurement
        for name, value in zip(
            SampleLog._fields,
            (
                meas.z,
                meas.h,
                meas.rotation_object_to_world,
                fd.f_r,
                state.q.copy(),
                state.v[th],
                closure,
                out.velocity_command,
            ),
            strict=True,
        ):
            rows[name].append(value)
        if k == n - 1:
            break
        command = out.velocity_command
        closure = 0.0
        for _ in range(n_sub):
            integ.step(state, tau_ff, servo_gain=gain, velocity_command=command, check=False)
            closure = max(closure, float(np.max(np.abs(state.closure_error()))))
    return SampleLog(*(np.array(rows[name]) for name in SampleLog._fields))
