"""Runs that start at the controller's own rest: settling before ``t = 0``.

A run's initial configuration (:func:`flexarm.statics.closed_chain_equilibrium`:
gravity with the joints *held*) is not in general a rest of the closed loop:
the velocity servo (eq. 24) holds no torque at zero velocity error, so with
gravity on the joints, or a hyperstatic internal force in the held statics, the
first samples would show the arms settling (a spike of the internal force, the
deflections moving to other values) and a user would read it as the
controller's response.

:func:`settle` therefore runs the closed loop of the chosen law and plant
*before* ``t = 0`` with the pre-start targets (the object's desired pose held at
its start value, zero internal wrench, no motion) until every velocity is below
``rest_tolerance``, or for at most ``rest_periods`` control periods. The run
then starts from that state with the law's internal state (integrators) and its
last command kept: at ``t = 0`` only the commanded steps and motions act.
Gravity compensation and feed-forward take part in the settling as in the run.

*Decision:* the start is taken as already at rest, and nothing is simulated,
when the largest acceleration of the first sample (the law's first command
applied at the initial configuration, solved in Python with a fresh solver so
that the run itself is untouched) is below :data:`REST_ACCELERATION`. ADAM's
pair (vertical joints, no gravity torque) is such a start, so its results stay
bit for bit.

*Its cost.* That test is two ProxSuite solves in Python (~0.8 ms, a fifth of the
section-6 run's Python). For flexarm's own laws that read no state and give no
sample torque (the section-6 hybrid laws), what it computes before the law's first
command (the state at ``q0``, the first solve with no torque, its task vectors) is
kept once per system and ``q0`` (:func:`flexarm.system_cache.system_memo`, keyed by
every input it reads), and its result per torque the law then commands: a later
run asks the law again and gets the acceleration today's two solves give, bit for
bit, without solving (:class:`_RestProbe`). Any other law, or a law view, computes
it as before.
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.interface import TaskMeasurement, measure_task, task_jacobian
from flexarm.control.scenario.plants import PlantSample, add_torques, law_view
from flexarm.control.scenario.sample_log import RestStart
from flexarm.dynamics import forward_dynamics
from flexarm.kkt import KKTSolver
from flexarm.state import SystemState
from flexarm.system_cache import dynamics_key, system_memo

__all__ = ["REST_ACCELERATION", "settle", "start_acceleration"]

#: Largest acceleration of a start taken as at rest [rad/s^2, m/s^2].
REST_ACCELERATION = 1e-8


def start_acceleration(ctx, q0) -> float:
    """Largest acceleration at ``q0`` at rest under the law's first command [rad/s^2, m/s^2].

    The first solve with the law's pre-start torque, the law's command on its sample,
    the second solve with the command's torque (module docstring); from the system's
    :class:`_RestProbe` when the law allows (:func:`_probe_allowed`), the same float.
    """
    view = law_view(ctx.system, q0)  # the law's measured state (flexarm.measurement), if any
    if view is not None or not _probe_allowed(ctx):
        return _solved_acceleration(ctx, q0, view)
    probe = _rest_probe(ctx.system, q0)
    command, ff = ctx.command(-1, probe.sample())
    tau = add_torques(ctx.gain * command, ff)
    return probe.acceleration(tau)


def _solved_acceleration(ctx, q0, view) -> float:
    """:func:`start_acceleration` solved: a state at ``q0``, two solves on a fresh solver."""
    system, gain = ctx.system, ctx.gain
    state = SystemState(system, q0)
    solver = KKTSolver()
    th = system.fmodel.theta_idx_v
    pre = ctx.pre_torque(state if view is None else view.update(state))
    tau0 = np.zeros(th.size) if pre is None else pre
    fd = forward_dynamics(state, tau0, solver)
    if view is None:
        meas = measure_task(state, fd.f_h)
        J = task_jacobian(state, meas.rotation_object_to_world)
        s = PlantSample(meas, J, state.q, state.v[th], state, fd.f_h, None, pre)
    else:
        s = view.sample(state, fd.f_h, pre)
    command, ff = ctx.command(-1, s)
    tau = add_torques(add_torques(gain * command, pre), ff)
    return float(np.max(np.abs(forward_dynamics(state, tau, solver, wrenches=False).ddq)))


def _probe_allowed(ctx) -> bool:
    """Whether the law's first command can be given a kept sample.

    flexarm's own laws (``trusted``: they change none of their inputs) that read no
    state and give no sample torque: the sample is then the same arrays whatever
    law asks, and the first solve's torque is zero.
    """
    return ctx.trusted and not ctx.needs_state and ctx.sample_torque is None


class _RestProbe:
    """What the rest test computes at ``q0`` before the law's command, kept for later runs.

    Made once per system and ``q0`` (:func:`_rest_probe`): the state at ``q0`` at rest,
    a fresh solver's first solve with zero torque, its task vectors and
    :math:`J_{D\\theta}` (read-only). :meth:`acceleration` gives the second solve's
    largest acceleration for a torque: on a fresh solver that made the first solve (the
    probe's own, once; else a new one that makes it again), kept per torque's bytes.
    """

    #: Most torques kept (beyond, they start over).
    MAX_TORQUES = 8

    def __init__(self, system, q0):
        state = SystemState(system, np.array(q0, dtype=float))  # its own q: kept read-only
        solver = KKTSolver()
        th = system.fmodel.theta_idx_v
        self._system, self._q0, self._n_theta = system, state.q, th.size
        fd = forward_dynamics(state, np.zeros(th.size), solver)
        meas = measure_task(state, fd.f_h)
        J = task_jacobian(state, meas.rotation_object_to_world)
        self._arrays = (*meas, J, state.q, state.v[th], fd.f_h)
        for arr in self._arrays:
            arr.flags.writeable = False
        self._state = state
        self._pending = [(state, solver)]  # the first solve's solver, for one second solve
        self._accelerations: dict[bytes, float] = {}

    def sample(self) -> PlantSample:
        """The law's sample at ``q0`` (copies: a law cannot reach the kept arrays)."""
        z, h, R, J, q, theta_dot, f_h = (arr.copy() for arr in self._arrays)
        meas = TaskMeasurement(z, h, R)
        return PlantSample(meas, J, q, theta_dot, self._state, f_h, None, None)

    def acceleration(self, tau) -> float:
        """Largest acceleration of the second solve with joint torques ``tau`` [N m]."""
        tau = np.asarray(tau, dtype=float)  # as the solve reads it: the key is its bytes
        key = tau.tobytes()
        acc = self._accelerations.get(key)
        if acc is not None:
            return acc
        try:
            state, solver = self._pending.pop()
        except IndexError:
            state, solver = SystemState(self._system, self._q0), KKTSolver()
            forward_dynamics(state, np.zeros(self._n_theta), solver)
        fd = forward_dynamics(state, tau, solver, wrenches=False)
        acc = float(np.max(np.abs(fd.ddq)))
        if len(self._accelerations) >= self.MAX_TORQUES:
            self._accelerations.clear()
        self._accelerations[key] = acc
        return acc


def _rest_probe(system, q0) -> _RestProbe:
    """The :class:`_RestProbe` of ``system`` at ``q0``, keyed by every input its solves read."""
    fm, obj = system.fmodel, system.object
    jd = fm.joint_dynamics
    friction = () if jd is None else (jd.damping, jd.friction, jd.velocity_band)
    inputs = (q0, obj.mass, obj.inertia, system.constrained_idx, *friction)
    key = ("rest_probe", *(np.asarray(a).tobytes() for a in inputs), *dynamics_key(system))
    return system_memo(system, key, lambda: _RestProbe(system, q0))


def settle(plant, ctx, q0, n_sub: int, max_periods: int, tolerance: float):
    """Settle the loop before ``t = 0`` (module docstring).

    Args:
        plant: The run's :class:`~flexarm.control.scenario.plants.KernelPlant` or ``PythonPlant``.
        ctx: The loop's context (law, desired task).
        q0: Initial configuration [rad, m].
        n_sub: Physics steps per control period.
        max_periods: Most control periods to settle.
        tolerance: Largest velocity at rest [rad/s, m/s].

    Returns:
        ``(command, feed-forward, torque over the next period, RestStart)``.
    """
    desired = ctx.desired
    ctx.rest_targets = (desired.z[0].copy(), np.zeros(12))
    acc = start_acceleration(ctx, q0)
    law_reset = getattr(ctx.law, "reset", None)
    if callable(law_reset):
        law_reset()
    command, ff, tau_period = np.zeros(ctx.n_theta), None, None
    if acc < REST_ACCELERATION:
        return command, ff, tau_period, RestStart(0, acc, 0.0)
    v_max = np.inf
    periods = 0
    while periods < max_periods:
        s = plant.sample(-1, n_sub if periods else 0, command, tau_period, ff)
        command, ff = ctx.command(-1, s)
        tau_period = add_torques(s.pre, ff)
        periods += 1
        v_max = float(np.max(np.abs(plant.velocity())))
        if periods > 1 and v_max < tolerance:
            break
    return command, ff, tau_period, RestStart(periods, acc, v_max)
