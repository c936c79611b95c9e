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
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.interface import measure_task, task_jacobian
from flexarm.control.scenario.plants import PlantSample, add_torques, law_view
from flexarm.control.scenario.sample_log import RestStart
from flexarm.dynamics import forward_dynamics
from flexarm.kkt import KKTSolver
from flexarm.state import SystemState

__all__ = ["REST_ACCELERATION", "settle", "start_acceleration"]

#: Largest acceleration of a start taken as at rest [rad/s^2, m/s^2].
REST_ACCELERATION = 1e-8


def start_acceleration(ctx, q0) -> float:
    """Largest acceleration at ``q0`` at rest under the law's first command [rad/s^2, m/s^2]."""
    system, gain = ctx.system, ctx.gain
    state = SystemState(system, q0)
    solver = KKTSolver()
    th = system.fmodel.theta_idx_v
    view = law_view(system, q0)  # the law's measured state (flexarm.measurement), if any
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
