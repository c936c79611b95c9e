"""Simulating the closed chain over time: :func:`simulate` and its :class:`Trajectory`.

:func:`simulate` runs a fixed-step integrator of :mod:`flexarm.integrator`
(:class:`~flexarm.integrator.SemiImplicitEuler` or
:class:`~flexarm.integrator.RK4`) from a start state with a torque callback,
on the Python path or, for the semi-implicit scheme, on the compiled kernel
(:class:`flexarm.kernel.StepKernel`, :func:`kernel_trajectory`); which path runs is
:func:`flexarm.kernel_path.use_kernel`'s choice.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .cooperative import CooperativeSystem
from .exceptions import InvalidInputError
from .input_checks import as_finite_vector, check_positive
from .integrator import RK4, SemiImplicitEuler
from .kernel import StepKernel, use_kernel
from .state import SystemState

__all__ = ["Trajectory", "kernel_trajectory", "simulate"]


class Trajectory(NamedTuple):
    """Time series of a simulation.

    Attributes:
        t: Times [s], ``(N,)``.
        q: Configurations, ``(N, nq)``.
        v: Velocities, ``(N, nv)``.
        f_r: Internal force at each sample (world-aligned), ``(N, 6)`` [N, N m].
        closure: Largest closure error at each sample, ``(N,)`` [m or rad].
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    f_r: np.ndarray
    closure: np.ndarray

    def energy(self, system: CooperativeSystem) -> np.ndarray:
        """Kinetic + gravity + spring energy at each sample [J]."""
        state = SystemState(system)
        out = np.empty(len(self.t))
        for k in range(len(self.t)):
            state.update(self.q[k], self.v[k], check=False)
            out[k] = state.energy()
        return out


def simulate(
    system: CooperativeSystem,
    duration: float,
    dt: float,
    q0=None,
    v0=None,
    torque: Callable[[float, SystemState], np.ndarray] | None = None,
    method: str = "semi-implicit",
    damping: bool = True,
    record_every: int = 1,
    kernel: bool | str | None = None,
) -> Trajectory:
    """Integrate the closed chain with a fixed step.

    Args:
        system: The cooperative system.
        duration: Simulated time [s].
        dt: Fixed step [s].
        q0: Initial configuration (default ``system.q0``).
        v0: Initial velocity (default zero) [rad/s, m/s].
        torque: ``torque(t, state) -> tau`` joint torques [N m] (default zero).
        method: ``"semi-implicit"`` or ``"rk4"``.
        damping: Include structural damping.
        record_every: Keep one sample every this many steps.
        kernel: ``"python"``, ``"compiled"`` or ``"auto"`` (default: the
            ``FLEXARM_KERNEL`` variable, else ``"auto"``); the semi-implicit
            method runs on :class:`flexarm.kernel.StepKernel` when selected.
    """
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    if method not in ("semi-implicit", "rk4"):
        raise InvalidInputError("method", method, "'semi-implicit' or 'rk4'")
    n_steps = round(duration / dt)
    if method == "semi-implicit" and use_kernel(kernel, system):
        springs = SemiImplicitEuler(system, dt, damping=damping).implicit_springs
        arrays = kernel_trajectory(
            system, n_steps, dt, q0, v0, torque, damping, record_every, springs
        )
        return Trajectory(*arrays)
    integ = (
        SemiImplicitEuler(system, dt, damping=damping)
        if method == "semi-implicit"
        else RK4(system, dt, damping=damping)
    )
    state = SystemState(system, system.q0 if q0 is None else q0, v0)
    return _python_trajectory(integ, state, n_steps, dt, torque, record_every)


def _python_trajectory(integ, state, n_steps: int, dt: float, torque, record_every: int):
    """The Python path of :func:`simulate`: ``n_steps`` steps of ``integ`` from ``state``."""
    n_theta = state.system.fmodel.n_theta
    ts, qs, vs, frs, cls = [], [], [], [], []
    f_r = np.zeros(6)
    for k in range(n_steps + 1):
        t = k * dt
        if k % record_every == 0:
            ts.append(t)
            qs.append(state.q.copy())
            vs.append(state.v.copy())
            frs.append(f_r.copy())
            cls.append(float(np.max(np.abs(state.closure_error()))))
        if k == n_steps:
            break
        tau = (
            np.zeros(n_theta)
            if torque is None
            else as_finite_vector("torque", torque(t, state), n_theta)
        )
        f_r = integ.step(state, tau, check=False)
    return Trajectory(np.array(ts), np.array(qs), np.array(vs), np.array(frs), np.array(cls))


def kernel_trajectory(
    system: CooperativeSystem,
    n_steps: int,
    dt: float,
    q0,
    v0,
    torque=None,
    damping: bool = True,
    record_every: int = 1,
    implicit_springs: bool = False,
) -> tuple[np.ndarray, ...]:
    """The loop of :func:`simulate` (semi-implicit) on the kernel.

    Returns:
        ``(t, q, v, f_r, closure)`` arrays of :class:`Trajectory`.
        With a ``torque(t, state)`` callback, a :class:`~flexarm.state.SystemState`
        is updated at every step for it; without, the kernel runs
        ``record_every`` steps per call.
    """
    kern = StepKernel(system, dt, damping=damping, implicit_springs=implicit_springs)
    kern.set_state(system.q0 if q0 is None else q0, np.zeros(system.nv) if v0 is None else v0)
    n_theta = system.fmodel.n_theta
    state = SystemState(system, kern.q, kern.v) if torque is not None else None
    ts, qs, vs, frs, cls = [], [], [], [], []
    f_r = np.zeros(6)
    closure = float(np.max(np.abs(kern.closure_error())))
    k = 0
    while True:
        if k % record_every == 0:
            ts.append(k * dt)
            qs.append(kern.q)
            vs.append(kern.v)
            frs.append(f_r.copy())
            cls.append(closure)
        if k == n_steps:
            break
        if torque is None:
            n = min(record_every - k % record_every, n_steps - k)
            tau = None
        else:
            n = 1
            tau = as_finite_vector("torque", torque(k * dt, state), n_theta)
        period = kern.advance(n, tau)
        f_r, closure = period.f_r, period.closure_last
        k += n
        if state is not None:
            state.update(kern.q, kern.v, check=False)
    return np.array(ts), np.array(qs), np.array(vs), np.array(frs), np.array(cls)
