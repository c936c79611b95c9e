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

from .law import (
    ControlSample,
    JointLimits,
    TaskMeasurement,
    as_law_output,
    check_law,
    hand_wrenches_from_task,
    measure_task,
    task_jacobian,
)
from .posture import joint_angles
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
        torque: The law's feed-forward torque of each sample ``(n, n_theta)``
            [N m] (zeros where it gave none).
    """

    z: np.ndarray
    h: np.ndarray
    rotation_absolute: np.ndarray
    f_r: np.ndarray
    q: np.ndarray
    theta_dot: np.ndarray
    closure: np.ndarray
    command: np.ndarray
    torque: np.ndarray | None = None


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
    ctrl,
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
        ctrl: The control law (:mod:`flexarm.control.law`), e.g. a
            :class:`~flexarm.control.hybrid.SymmetricHybridController`.
        desired: From :func:`desired_task`.
        q0: Initial configuration (on the constraint) [rad, m].
        servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        integrator: The physics step (its ``dt``, ``beta`` and spring treatment).
        n_sub: Physics steps per control period.
        compiled: Run on :class:`~flexarm.kernel.StepKernel` (else Python).
        progress_label: Show a tqdm bar with this label (``None``: no bar).
    """
    check_law(ctrl)
    reset = getattr(ctrl, "reset", None)
    if callable(reset):
        reset()
    n = desired.t.size
    iterator = range(n)
    if progress_label is not None:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc=progress_label, unit="sample")
    loop = _compiled_loop if compiled else _python_loop
    ctx = _LoopContext(system, ctrl, desired, servo_gain)
    return loop(ctx, q0, integrator, n_sub, iterator)


def _add(a, b):
    """``a + b`` where either may be ``None`` (no torque)."""
    if b is None:
        return a
    return b if a is None else a + b


class _LoopContext:
    """What both loops share: the law, its fixed inputs, and the record of its torques."""

    def __init__(self, system, law, desired, gain):
        self.system = system
        self.law = law
        self.desired = desired
        self.gain = gain
        self.n_theta = system.fmodel.n_theta
        self.limits = JointLimits.from_system(system)
        self.needs_state = bool(getattr(law, "needs_state", False))
        self.sample_torque = getattr(law, "sample_torque", None)
        self.torques = np.zeros((desired.t.size, self.n_theta))
        self._theta_q = _theta_q_indices(system)

    def theta(self, q) -> np.ndarray:
        if self._theta_q is None:
            return joint_angles(self.system, q)
        return q[self._theta_q]

    def pre_torque(self, state):
        """The law's torque at the sampled configuration (``sample_torque``), or ``None``."""
        return None if self.sample_torque is None else self.sample_torque(state)

    def command(self, k, meas, J, q, theta_dot, state, f_h, svd):
        """The law at sample ``k``: ``(velocity command, feed-forward torque or None)``."""
        d = self.desired
        sample = ControlSample(
            k,
            float(d.t[k]),
            meas.z,
            meas.h,
            meas.rotation_object_to_world,
            J,
            self.theta(q),
            theta_dot,
            d.z[k],
            d.z_dot[k],
            d.h,
            self.limits,
            self.gain,
            f_h,
            state,
            svd,
        )
        out = as_law_output(self.law.command(sample), self.n_theta)
        if out.feedforward_torque is not None:
            self.torques[k] = out.feedforward_torque
        return out


def _theta_q_indices(system) -> np.ndarray | None:
    """Indices in ``q`` of the actuated joints if each has one coordinate (else ``None``)."""
    model = system.model
    idx = []
    for iv in system.fmodel.theta_idx_v:
        j = next(j for j in range(1, model.njoints) if model.joints[j].idx_v == int(iv))
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            return None
        idx.append(model.joints[j].idx_q)
    return np.array(idx, dtype=int)


def _compiled_loop(ctx, q0, integ, n_sub, iterator) -> SampleLog:
    system, gain = ctx.system, ctx.gain
    kern = StepKernel(system, integ.dt, integ.beta, implicit_springs=integ.implicit_springs)
    kern.set_state(q0, np.zeros(system.nv))
    n = ctx.desired.t.size
    rec = kern.sample_record(n, gain)
    command = np.zeros(ctx.n_theta)
    commands = np.zeros((n, command.size))
    J, svd = rec.task_jacobian, rec.svd
    # A law that reads the state (posture task, gravity compensation) gets a
    # SystemState of the sample; then the period and the sample are two calls.
    split = ctx.needs_state or ctx.sample_torque is not None
    aux_state = SystemState(system, q0) if split else None
    tau_period = None  # torque held over the period before the sample
    ff = None  # the law's feed-forward torque of the last sample
    closure = 0.0
    for k in iterator:
        f_h = None
        if split:
            if k:
                closure = kern.advance_closure(n_sub, tau_period, gain, command)
            aux_state.update(kern.q, kern.v, check=False)
            pre = ctx.pre_torque(aux_state)
            kern.record(rec, k, 0, command, None, _add(pre, ff), closure)
        else:
            pre = None
            kern.record(rec, k, n_sub if k else 0, command, ff, ff)
        meas = TaskMeasurement(rec.z[k], rec.h[k], rec.rotation_absolute[k])
        if ctx.needs_state:
            f_h = hand_wrenches_from_task(aux_state, meas.h, meas.rotation_object_to_world)
        command, ff = ctx.command(k, meas, J, rec.q[k], rec.theta_dot[k], aux_state, f_h, svd)
        tau_period = _add(pre, ff)
        commands[k] = command
    return SampleLog(
        rec.z,
        rec.h,
        rec.rotation_absolute,
        rec.f_r,
        rec.q,
        rec.theta_dot,
        rec.closure,
        commands,
        ctx.torques,
    )


def _python_loop(ctx, q0, integ, n_sub, iterator) -> SampleLog:
    system, gain = ctx.system, ctx.gain
    state = SystemState(system, q0)
    solver = KKTSolver()
    th = system.fmodel.theta_idx_v
    command = np.zeros(th.size)
    fields = SampleLog._fields[:-1]
    rows = {k: [] for k in fields}
    ff = None
    closure = 0.0
    n = ctx.desired.t.size
    for k in iterator:
        # Wrist sensors: the closed-chain solve at the sample, servo torque held since the last one.
        tau = gain * (command - state.v[th])
        pre = ctx.pre_torque(state)
        tau_sample = _add(pre, ff)
        if tau_sample is not None:
            tau = tau + tau_sample
        fd = forward_dynamics(state, tau, solver)
        meas = measure_task(state, fd.f_h)
        J = task_jacobian(state, meas.rotation_object_to_world)
        theta_dot = state.v[th]
        out_cmd, ff = ctx.command(k, meas, J, state.q, theta_dot, state, fd.f_h, None)
        values = (
            meas.z,
            meas.h,
            meas.rotation_object_to_world,
            fd.f_r,
            state.q.copy(),
            theta_dot,
            closure,
            out_cmd,
        )
        for name, value in zip(fields, values, strict=True):
            rows[name].append(value)
        if k == n - 1:
            break
        command = out_cmd
        tau_period = _add(pre, ff)
        closure = 0.0
        for _ in range(n_sub):
            integ.step(state, tau_period, servo_gain=gain, velocity_command=command, check=False)
            closure = max(closure, float(np.max(np.abs(state.closure_error()))))
    return SampleLog(*(np.array(rows[name]) for name in fields), ctx.torques)
