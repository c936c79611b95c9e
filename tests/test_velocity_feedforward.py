"""Velocity feed-forward (flexarm.control.laws.velocity_feedforward): S z_dot_d on the task rate.

Checked against eq. (29) with the planned velocity added by hand: the task rate
becomes :math:`S K_{zp} e_z + S\\dot z_d` (bit for bit, the same two products),
the force-controlled rows of :math:`\\dot z_d` are dropped, and a run without
motion is unchanged by the term.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm.control import Experiment, VelocityServo, run_experiment
from flexarm.control.laws import VelocityFeedforward
from flexarm.control.laws.interface import measure_task, task_jacobian
from flexarm.exceptions import InvalidInputError
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

EXP = Experiment()
SERVO = VelocityServo.adam()


@pytest.fixture(scope="module")
def inputs(adam):
    state = SystemState(adam, closed_chain_equilibrium(adam).q)
    meas = measure_task(state, np.zeros((2, 6)))
    z_d = meas.z + np.r_[0.004, -0.002, 0.0, np.zeros(9)]
    return meas, task_jacobian(state), z_d, meas.h.copy(), state


def _laws(adam):
    on = dataclasses.replace(EXP, velocity_feedforward=True)
    return EXP.controller(adam, SERVO.gain), on.controller(adam, SERVO.gain)


def test_it_adds_the_position_controlled_planned_velocity(adam, inputs):
    meas, J, z_d, h_d, state = inputs
    z_dot = np.random.default_rng(1).normal(size=12)  # force-controlled rows too: S drops them
    plain, law = _laws(adam)
    assert [type(t) for t in law.terms.terms if t.active] == [VelocityFeedforward]
    a = plain.update_measured(meas, J, z_d, h_d, z_dot, state=state)
    b = law.update_measured(meas, J, z_d, h_d, z_dot, state=state)
    np.testing.assert_array_equal(a.task_rate, (plain.selection * plain.K_zp) * a.z_error)
    np.testing.assert_array_equal(b.task_rate, a.task_rate + plain.selection * z_dot)
    # Without a planned velocity it adds nothing.
    c = law.update_measured(meas, J, z_d, h_d, None, state=state)
    np.testing.assert_array_equal(c.velocity_command, a.velocity_command)


def test_a_bad_planned_velocity_is_named(adam, inputs):
    meas, J, z_d, h_d, state = inputs
    law = _laws(adam)[1]
    for bad in (np.full(12, np.nan), np.zeros(6)):
        with pytest.raises(InvalidInputError) as err:
            law.update_measured(meas, J, z_d, h_d, bad, state=state)
        assert err.value.field == "z_desired_velocity"


def test_without_motion_it_changes_nothing(adam):
    still = dataclasses.replace(EXP, motion_distance=0.0, duration=0.5)
    runs = [
        run_experiment(adam, "integral", dataclasses.replace(still, velocity_feedforward=on))
        for on in (False, True)
    ]
    np.testing.assert_array_equal(runs[0].command, runs[1].command)
