"""The control-sample loop of the section-6 scenario: one loop for every plant.

:func:`run_samples` runs the sampled loop of :func:`flexarm.control.run_experiment`:
at each control instant the plant's sample (wrist sensors with the servo torque
held since the last sample, task vectors, :math:`J_{D\\theta}`), the law's
``command`` (:mod:`flexarm.control.laws.interface`), then one control period of
the plant with the new command and torque held. Before ``t = 0`` the rest start
(:mod:`flexarm.control.scenario.rest`) and the plant's own ``start`` (the
compliant grasp's held start, the linear plant's operating point); a plant may
end the run early (``ended``: the compliant grasp lost the object). It returns
the plant's record (a :class:`SampleLog`); :mod:`flexarm.control.scenario.result`
derives the reported columns from it, for every plant alike.

The plants (the contract: :mod:`flexarm.control.scenario.plants`):

* **Compiled** (:class:`flexarm.kernel.StepKernel`, the rigid closed chain): one
  C++ call per sample advances the period and writes the next sample (servo
  torque, sensors, task vectors, :math:`J_{D\\theta}` and its SVD, state) into
  the record arrays in place (:meth:`StepKernel.record`); only the law runs in
  Python, on views of those arrays. Its inputs are the ones the Python path
  gives it, bit for bit, so both paths share one implementation of the law.
* **Python** (the rigid closed chain): :func:`flexarm.dynamics.forward_dynamics`
  and :class:`SemiImplicitEuler`.
* **Compliant grasp** (:mod:`flexarm.control.scenario.compliant_plant`) and the
  **linear ZOH model** (:mod:`flexarm.control.scenario.linear_plant`).

The desired task vectors of every sample are made before the loop
(:meth:`QuinticTrajectory.sampled`, the same values as ``position(t)``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexarm.control.laws.interface import (
    ControlLaw,
    ControlSample,
    JointLimits,
    add_torques,
    as_law_output,
    check_law,
    has_trusted_output,
)
from flexarm.control.laws.posture import joint_angles, theta_q_indices
from flexarm.control.laws.user_law import call_user_law
from flexarm.control.scenario.sample_log import RestStart, SampleLog
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.cooperative import CooperativeSystem
from flexarm.integrator import SemiImplicitEuler

__all__ = ["DesiredTask", "RestStart", "SampleLog", "desired_task", "run_samples"]


class DesiredTask(NamedTuple):
    """Desired task vectors at every sample.

    Attributes:
        t: Sample times ``(n,)`` [s].
        z: :math:`z_d` ``(n, 12)``: the trajectory's position, the initial
            rotation vector, zero internal parts [m, rad].
        z_dot: :math:`\\dot z_d` ``(n, 12)`` [m/s, rad/s].
        h: :math:`h_d` ``(12,)``, held [N, N m].
        trajectory: The plan they sample (``position(t)``, ``velocity(t)``), given
            to a law with a ``plan`` hook before the run (``None``: none).
    """

    t: np.ndarray
    z: np.ndarray
    z_dot: np.ndarray
    h: np.ndarray
    trajectory: QuinticTrajectory | None = None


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
    t, positions, velocities = trajectory.sampled(n_samples, control_period)
    z = np.zeros((n_samples, 12))
    z[:, :3] = positions
    z[:, 3:6] = rotvec0
    z_dot = np.zeros((n_samples, 12))
    z_dot[:, :3] = velocities
    return DesiredTask(t, z, z_dot, np.asarray(h_desired, dtype=float), trajectory)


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
    rest_periods: int = 0,
    rest_tolerance: float = 1e-6,
    plant=None,
) -> SampleLog:
    """Run the sampled loop from rest at ``q0`` (see the module docstring).

    Args:
        system: The cooperative system.
        ctrl: The control law (:mod:`flexarm.control.laws.interface`), e.g. a
            :class:`~flexarm.control.laws.hybrid.SymmetricHybridController`.
        desired: From :func:`desired_task`.
        q0: Initial configuration (on the constraint) [rad, m].
        servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        integrator: The physics step (its ``dt``, ``beta`` and spring treatment).
        n_sub: Physics steps per control period.
        compiled: Run on :class:`~flexarm.kernel.StepKernel` (else Python).
        progress_label: Show a tqdm bar with this label (``None``: no bar).
        rest_periods: Settle at most this many control periods before ``t = 0``
            (0: start at ``q0`` as given). See :mod:`flexarm.control.scenario.rest`.
        rest_tolerance: Settling ends when every velocity is below it [rad/s, m/s].
        plant: Builds the plant, ``plant(ctx, q0, integrator, n_sub, n_rows)``
            (the contract of :mod:`flexarm.control.scenario.plants`); ``None``:
            :class:`~flexarm.control.scenario.plants.KernelPlant` if ``compiled``,
            else :class:`~flexarm.control.scenario.plants.PythonPlant`.

    Returns:
        The plant's record (``plant.log``), as many rows as samples were taken
        (fewer than ``desired`` has when the plant ended the run early).
    """
    from flexarm.control.scenario.compiled_qp import run_compiled_qp
    from flexarm.control.scenario.plants import KernelPlant, PythonPlant
    from flexarm.control.scenario.rest import settle

    _prepare_law(ctrl, desired)
    ctx = _LoopContext(system, ctrl, desired, servo_gain)
    make = plant if plant is not None else (KernelPlant if compiled else PythonPlant)
    plant = make(ctx, q0, integrator, n_sub, desired.t.size)
    log = run_compiled_qp(plant, ctx, q0, n_sub, (rest_periods, rest_tolerance), progress_label)
    if log is not None:  # the QP law compiled: the rest start and the samples in the kernel
        return log
    held = (np.zeros(ctx.n_theta), None, None)  # command, feed-forward, torque over the period
    rest = None
    if rest_periods:
        *held, rest = settle(plant, ctx, q0, n_sub, rest_periods, rest_tolerance)
    first = n_sub if rest is not None and rest.periods else 0
    start = getattr(plant, "start", None)
    if callable(start):  # the plant's own start (held grasp, operating point)
        *held, first = start(ctx, *held, first)
    commands, taken = _sample_run(plant, ctx, held, n_sub, first, progress_label)
    return plant.log(commands[:taken], ctx.torques[:taken], rest)


def _prepare_law(ctrl, desired: DesiredTask) -> None:
    """Check the law, reset it, and give it the plan if it has a ``plan`` hook."""
    check_law(ctrl)
    reset = getattr(ctrl, "reset", None)
    if callable(reset):
        call_user_law(ctrl, reset, where="in reset()")
    plan = getattr(ctrl, "plan", None)
    if callable(plan) and desired.trajectory is not None:
        # a law that re-times the plan (flexarm.control.laws.retiming)
        call_user_law(ctrl, plan, desired.trajectory, where="in plan()")


def _sample_run(plant, ctx, held, n_sub: int, first: int, progress_label):
    """Samples ``k = 0, 1, ...`` until the end or the plant's ``ended``: ``(commands, taken)``.

    The hybrid law with built-in terms on the kernel's plant runs compiled
    (:mod:`flexarm.control.scenario.compiled_law`), the same samples bit for bit.
    """
    from flexarm.control.scenario.compiled_law import compiled_law, run_compiled

    command, ff, tau_period = held
    n = ctx.desired.t.size
    commands = np.zeros((n, ctx.n_theta))
    start = 0
    law = compiled_law(ctx, plant)
    if law is not None:  # the hybrid law in the kernel: one call for the samples
        schedule = (first, n_sub, progress_label)
        start, held = run_compiled(plant, ctx, law, held, schedule, commands)
        command, ff, tau_period = held
    iterator = range(start, n)
    if progress_label is not None and law is None:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc=progress_label, unit="sample")
    taken = n
    for k in iterator:
        s = plant.sample(k, n_sub if k else first, command, tau_period, ff)
        command, ff = ctx.command(k, s)
        tau_period = add_torques(s.pre, ff)
        commands[k] = command
        if getattr(plant, "ended", False):  # e.g. the compliant grasp lost the object
            taken = k + 1
            break
    return commands, taken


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
        self.sample_torque = _sample_torque_hook(law)
        self.torques = np.zeros((desired.t.size, self.n_theta))
        self._theta_q = theta_q_indices(system)
        self.rest_targets = None  # (z_d, h_d) while settling before t = 0
        # flexarm's own laws return a valid LawOutput: validated only for the others.
        self.trusted = has_trusted_output(law)
        self._times = desired.t.tolist()  # the same floats as float(t[k])

    def theta(self, q) -> np.ndarray:
        if self._theta_q is None:
            return joint_angles(self.system, q)
        return q[self._theta_q]

    def pre_torque(self, state):
        """The law's torque at the sampled configuration (``sample_torque``), or ``None``."""
        return None if self.sample_torque is None else self.sample_torque(state)

    def command(self, k, s):
        """The law at sample ``k`` (``k < 0``: settling before ``t = 0``).

        Returns ``(velocity command, feed-forward torque or None)``.
        """
        d = self.desired
        if k < 0:
            z_d, h_d = self.rest_targets
            t, z_dot = k * float(d.t[1] - d.t[0]) if d.t.size > 1 else 0.0, np.zeros(12)
            z_dot_next = None
        else:
            z_d, h_d, t, z_dot = d.z[k], d.h, self._times[k], d.z_dot[k]
            z_dot_next = d.z_dot[min(k + 1, d.t.size - 1)]
        meas = s.meas
        sample = ControlSample(
            k,
            t,
            meas.z,
            meas.h,
            meas.rotation_object_to_world,
            s.J,
            self.theta(s.q),
            s.theta_dot,
            z_d,
            z_dot,
            h_d,
            self.limits,
            self.gain,
            s.f_h,
            s.state,
            s.svd,
            s.pre,
            z_dot_next,
        )
        if self.trusted:
            out = self.law.command(sample)
        else:  # a user's law: its own exception is one line naming it (ControllerError)
            out = call_user_law(self.law, self.law.command, sample, where=f"at t = {t:.4g} s")
            out = as_law_output(out, self.n_theta)
        if out.feedforward_torque is not None and k >= 0:
            self.torques[k] = out.feedforward_torque
        return out


def _sample_torque_hook(law):
    """The law's ``sample_torque`` if it may give a torque, else ``None``.

    ``None`` for a law without the hook, one that keeps :class:`ControlLaw`'s
    (always ``None``), or one whose ``uses_sample_torque`` is false (the hybrid
    law without gravity compensation): then the compiled path advances the
    period and records the sample in one call, without a Python state update.
    """
    hook = getattr(law, "sample_torque", None)
    if hook is None or getattr(type(law), "sample_torque", None) is ControlLaw.sample_torque:
        return None
    return hook if getattr(law, "uses_sample_torque", True) else None
