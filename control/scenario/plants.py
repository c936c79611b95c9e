"""The plants of the scenario's sample loop, one sample at a time, and the rigid ones.

**The plant contract** (what :func:`~flexarm.control.scenario.sample_loop.run_samples`
calls; every plant of :func:`~flexarm.control.run_experiment` keeps it):

* ``sample(k, n, command, tau_period, ff) -> PlantSample``: advance ``n``
  physics steps (one control period, or 0) with the servo command
  :math:`\\dot\\theta_c` [rad/s] and the torque ``tau_period`` [N m] held, then
  take control sample ``k``: wrist sensors with the servo torque
  :math:`\\Lambda(\\dot\\theta_c - \\dot\\theta) + \\tau_{sample} + \\tau_{ff}` (``ff``
  the law's feed-forward held since the last sample), task vectors,
  :math:`J_{D\\theta}`. Rows ``k >= 0`` are recorded; ``k < 0`` are the settling
  samples before ``t = 0`` (:mod:`flexarm.control.scenario.rest`), not recorded;
* ``velocity()``: the current generalised velocity [rad/s, m/s] (the rest start's test);
* ``log(commands, torques, rest) -> SampleLog``: the record of the run;
* optionally ``start(ctx, command, ff, tau_period, first) -> (command, ff,
  tau_period, first)``, called once after the rest start and before ``t = 0``
  (the compliant grasp's held start, the linear plant's operating point), and
  ``ended``, true after a sample that ends the run early (the compliant grasp's
  lost object).

**What the law is given** (:mod:`flexarm.measurement`): a system with flexible
joints whose link side no sensor measures gives the law the *measured
configuration* (the joint springs at rest), from which its task vectors, its
:math:`J_{D\\theta}`, its state and its sample torque are computed
(:class:`LawView`); the physics and the record stay on the true configuration.
Every other system gives the law the true state, exactly as before.

The rigid closed chain (the KKT weld, eqs. 15-22) has two paths:
:class:`KernelPlant` (the compiled :class:`~flexarm.kernel.StepKernel`) and
:class:`PythonPlant` (:func:`flexarm.dynamics.forward_dynamics` and
:class:`~flexarm.integrator.SemiImplicitEuler`). The compliant grasp is
:class:`~flexarm.control.scenario.compliant_plant.CompliantPlant`, the linear
ZOH model :class:`~flexarm.control.scenario.linear_plant.LinearSamplePlant`;
both run on a :class:`PythonPlant` or :class:`KernelPlant` before ``t = 0``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexarm.control.laws.interface import (
    TaskMeasurement,
    add_torques,
    hand_wrenches_from_task,
    measure_task,
    task_jacobian,
)
from flexarm.control.scenario.sample_log import SampleLog
from flexarm.dynamics import forward_dynamics
from flexarm.kernel import StepKernel
from flexarm.kkt import KKTSolver
from flexarm.measurement import Measurement
from flexarm.state import SystemState
from flexarm.system_cache import system_memo

__all__ = ["KernelPlant", "LawView", "PlantSample", "PythonPlant", "add_torques", "law_view"]


class PlantSample(NamedTuple):
    """One control sample of a plant (what the law's :class:`ControlSample` is made of).

    Attributes:
        meas: Task measurement.
        J: :math:`J_{D\\theta}`.
        q: Configuration.
        theta_dot: Actuated joint rates [rad/s].
        state: Sampled :class:`SystemState` (``None`` if the law needs none).
        f_h: Wrist wrenches ``(2, 6)`` (``None`` likewise).
        svd: The thin SVD ``(U, s, Vt)`` of ``J`` (the kernel's, or NumPy's on the Python path).
        pre: The law's ``sample_torque`` at the sample, or ``None`` [N m].
    """

    meas: TaskMeasurement
    J: np.ndarray
    q: np.ndarray
    theta_dot: np.ndarray
    state: SystemState | None
    f_h: np.ndarray | None
    svd: tuple | None
    pre: np.ndarray | None


class LawView:
    """The law's view of the samples of a system with unmeasured joint springs.

    Made by :func:`law_view`; it keeps a second :class:`~flexarm.state.SystemState`
    at the measured configuration (:class:`flexarm.measurement.Measurement`).

    Args:
        system: The cooperative system.
        q0: The start [rad, m].

    Attributes:
        measurement: What is measured.
        state: The measured state of the last :meth:`update`.
    """

    def __init__(self, system, q0):
        self.measurement = Measurement(system)
        self.state = SystemState(system, self.measurement.configuration(q0))

    def update(self, true_state: SystemState) -> SystemState:
        """The measured state of ``true_state`` (the law's state, its sample torque's)."""
        m = self.measurement
        self.state.update(m.configuration(true_state.q), m.velocity(true_state.v), check=False)
        return self.state

    def sample(self, true_state: SystemState, f_h, pre) -> PlantSample:
        """The law's sample at the measured state of the last :meth:`update`.

        Args:
            true_state: The true state (the hands' true orientations).
            f_h: The true wrist wrenches ``(2, 6)`` [N, N m].
            pre: The law's sample torque (at the measured state) [N m] or ``None``.
        """
        state = self.state
        f_m = Measurement.hand_wrenches(true_state, state, f_h)
        meas = measure_task(state, f_m)
        J = task_jacobian(state, meas.rotation_object_to_world)
        svd = np.linalg.svd(J, full_matrices=False)
        theta_dot = true_state.v[true_state.system.fmodel.theta_idx_v]
        return PlantSample(meas, J, state.q, theta_dot, state, f_m, svd, pre)


def law_view(system, q0) -> LawView | None:
    """A :class:`LawView` if ``system`` has unmeasured joint springs, else ``None``."""
    active = system_memo(system, ("unmeasured_springs",), lambda: Measurement(system).active)
    return LawView(system, q0) if active else None


class KernelPlant:
    """The compiled path: one :meth:`StepKernel.record` per sample, rows written in place."""

    def __init__(self, ctx, q0, integ, n_sub, n_rows):
        system = ctx.system
        self.ctx, self.gain = ctx, ctx.gain
        kern = StepKernel(
            system,
            integ.dt,
            integ.beta,
            implicit_springs=integ.implicit_springs,
            spring_frequency=integ.omega_max,
            q=q0,
        )
        self.kern = kern
        self.rec = kern.sample_record(n_rows, ctx.gain)
        self._scratch = None
        # A law that reads the state (posture task, gravity compensation) gets a
        # SystemState of the sample; then the period and the sample are two calls.
        self.view = law_view(system, q0)
        self.split = ctx.needs_state or ctx.sample_torque is not None or self.view is not None
        self.aux_state = SystemState(system, q0) if self.split else None

    def velocity(self) -> np.ndarray:
        """The current generalised velocity [rad/s, m/s]."""
        return self.kern.v

    def sample(self, k, n, command, tau_period, ff) -> PlantSample:
        kern, ctx = self.kern, self.ctx
        if k < 0:
            if self._scratch is None:
                self._scratch = kern.sample_record(1, self.gain)
            rec, row = self._scratch, 0
        else:
            rec, row = self.rec, k
        pre = f_h = None
        view = self.view
        if self.split:
            closure = kern.advance_closure(n, tau_period, self.gain, command) if n else 0.0
            self.aux_state.update(kern.q, kern.v, check=False)
            pre = ctx.pre_torque(self.aux_state if view is None else view.update(self.aux_state))
            kern.record(rec, row, 0, command, None, add_torques(pre, ff), closure)
        else:
            kern.record(rec, row, n, command, ff, ff)
        meas = TaskMeasurement(rec.z[row], rec.h[row], rec.rotation_object_to_world[row])
        if view is not None:  # the record is the truth; the law sees the measured state
            f_h = hand_wrenches_from_task(self.aux_state, meas.h, meas.rotation_object_to_world)
            return view.sample(self.aux_state, f_h, pre)
        if ctx.needs_state:
            f_h = hand_wrenches_from_task(self.aux_state, meas.h, meas.rotation_object_to_world)
        return PlantSample(
            meas,
            rec.task_jacobian,
            rec.q[row],
            rec.theta_dot[row],
            self.aux_state,
            f_h,
            rec.svd,
            pre,
        )

    def recorded(self, k: int) -> PlantSample:
        """Sample ``k`` as the record holds it, the kernel standing at its state.

        The compiled law's run stops there (a singular :math:`J_{D\\theta}`) and hands the
        sample to the Python law; a law whose terms read the state (the posture task,
        gravity compensation) gets it as :meth:`sample` gives it (no measured-state view:
        the compiled law runs without one).
        """
        rec, ctx = self.rec, self.ctx
        meas = TaskMeasurement(rec.z[k], rec.h[k], rec.rotation_object_to_world[k])
        state = f_h = pre = None
        if self.split:
            self.aux_state.update(self.kern.q, self.kern.v, check=False)
            state = self.aux_state
            pre = ctx.pre_torque(state)
            if ctx.needs_state:
                f_h = hand_wrenches_from_task(state, meas.h, meas.rotation_object_to_world)
        return PlantSample(
            meas, rec.task_jacobian, rec.q[k], rec.theta_dot[k], state, f_h, rec.svd, pre
        )

    def log(self, commands, torques, rest):
        rec = self.rec
        return SampleLog(
            rec.z,
            rec.h,
            rec.rotation_object_to_world,
            rec.f_r,
            rec.q,
            rec.theta_dot,
            rec.closure,
            commands,
            torques,
            rest,
        )


class PythonPlant:
    """The Python path: the reference the kernel is checked against."""

    _FIELDS = ("z", "h", "rotation_object_to_world", "f_r", "q", "theta_dot", "closure")

    def __init__(self, ctx, q0, integ, n_sub, n_rows):
        self.ctx, self.gain, self.integ = ctx, ctx.gain, integ
        self.state = SystemState(ctx.system, q0)
        self.solver = KKTSolver()
        self.th = ctx.system.fmodel.theta_idx_v
        self.rows = {k: [] for k in self._FIELDS}
        self.view = law_view(ctx.system, q0)
        self.f_h = None  # the true wrist wrenches of the last sample

    def velocity(self) -> np.ndarray:
        return self.state.v.copy()

    def sample(self, k, n, command, tau_period, ff) -> PlantSample:
        state, gain, th, ctx = self.state, self.gain, self.th, self.ctx
        # n steps with the inputs held; the largest closure error after each step
        closure = self.integ.advance(state, n, tau_period, gain, command, check=False).closure_max
        # Wrist sensors: the closed-chain solve at the sample, servo torque held since the last one.
        tau = gain * (command - state.v[th])
        view = self.view
        pre = ctx.pre_torque(state if view is None else view.update(state))
        tau_sample = add_torques(pre, ff)
        if tau_sample is not None:
            tau = tau + tau_sample
        fd = forward_dynamics(state, tau, self.solver)
        self.f_h = fd.f_h
        meas = measure_task(state, fd.f_h)
        theta_dot = state.v[th]
        if k >= 0:
            values = (meas.z, meas.h, meas.rotation_object_to_world, fd.f_r, state.q.copy())
            for name, value in zip(self._FIELDS, (*values, theta_dot, closure), strict=True):
                self.rows[name].append(value)
        if view is not None:  # the record is the truth; the law sees the measured state
            return view.sample(state, fd.f_h, pre)
        J = task_jacobian(state, meas.rotation_object_to_world)
        svd = np.linalg.svd(J, full_matrices=False)  # once, for the law (and its QP)
        return PlantSample(meas, J, state.q, theta_dot, state, fd.f_h, svd, pre)

    def log(self, commands, torques, rest):
        arrays = (np.array(self.rows[name]) for name in self._FIELDS)
        return SampleLog(*arrays, commands, torques, rest)
