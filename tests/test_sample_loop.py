"""The scenario's sample loop on both paths: desired vectors, records, and their agreement.

The compiled loop is checked against the Python loop (the reference), and each
record against independent quantities: the desired vectors against the
trajectory evaluated sample by sample, the wrist-sensor internal force against
the closed-chain solver's multipliers.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import Experiment
from flexarm.control.scenario.sample_loop import SampleLog, desired_task, run_samples
from flexarm.control.scenario.servo import VelocityServo
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.integrator import SemiImplicitEuler
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium
from flexarm.workspace import workspace_position

EXP = dataclasses.replace(Experiment(), duration=0.3)


@pytest.fixture(scope="module")
def setup():
    pair = adam_system()
    q0 = closed_chain_equilibrium(pair).q
    wp = workspace_position(SystemState(pair, q0))
    R0, p0 = wp.rotation_object_to_world, wp.z[:3]
    traj = QuinticTrajectory(p0, p0 + 0.05 * R0[:, 1], 0.0, 0.2)
    h_d = np.zeros(12)
    h_d[6:] = EXP.internal_wrench()
    n = round(EXP.duration / EXP.control_period) + 1
    desired = desired_task(traj, wp.z[3:6], h_d, n, EXP.control_period)
    return pair, q0, traj, wp, desired


@pytest.fixture(scope="module")
def logs(setup):
    pair, q0, _, _, desired = setup
    gain = VelocityServo.adam().gain
    out = {}
    for compiled in (False, True) if fk.AVAILABLE else (False,):
        ctrl = EXP.controller(pair, gain, "integral")
        integ = SemiImplicitEuler(pair, EXP.physics_step, beta=EXP.baumgarte_beta)
        out[compiled] = run_samples(
            pair, ctrl, desired, q0, gain, integ, EXP.steps_per_sample(), compiled
        )
    return out


def test_desired_task_is_the_trajectory_sample_by_sample(setup):
    _, _, traj, wp, desired = setup
    n = desired.t.size
    np.testing.assert_array_equal(desired.t, [k * EXP.control_period for k in range(n)])
    for k, t in enumerate(desired.t):
        np.testing.assert_array_equal(desired.z[k, :3], traj.position(t))
        np.testing.assert_array_equal(desired.z[k, 3:6], wp.z[3:6])
        np.testing.assert_array_equal(desired.z_dot[k, :3], traj.velocity(t))
    assert not desired.z[:, 6:].any() and not desired.z_dot[:, 3:].any()


@pytest.mark.parametrize("compiled", [False, True])
def test_the_record_starts_at_rest_and_its_force_is_the_solvers(logs, setup, compiled):
    if compiled not in logs:
        pytest.skip(f"no kernel: {fk.UNAVAILABLE_REASON}")
    q0 = setup[1]
    log = logs[compiled]
    n = setup[4].t.size
    assert all(getattr(log, f).shape[0] == n for f in SampleLog._fields if f != "rest")
    np.testing.assert_array_equal(log.q[0], q0)
    assert log.closure[0] == 0.0 and np.all(log.closure[1:] < 1e-6)  # velocity-level closure
    np.testing.assert_array_equal(log.theta_dot[0], 0.0)
    # Wrist sensors (h, object frame) against the solver's multipliers (world-aligned).
    f_obj = np.einsum("nji,nj->ni", log.rotation_object_to_world, log.f_r[:, :3])
    np.testing.assert_allclose(log.h[:, 6:9], f_obj, rtol=0, atol=1e-8)
    # The force law pulls the internal force towards its target.
    assert abs(log.h[-1, 6] - EXP.internal_force) < abs(log.h[1, 6] - EXP.internal_force)


def test_the_compiled_loop_records_what_the_python_loop_does(logs):
    if True not in logs:
        pytest.skip(f"no kernel: {fk.UNAVAILABLE_REASON}")
    py, ck = logs[False], logs[True]
    np.testing.assert_allclose(ck.q, py.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ck.z, py.z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ck.h, py.h, rtol=0, atol=1e-8)
    np.testing.assert_allclose(
        ck.rotation_object_to_world, py.rotation_object_to_world, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(ck.theta_dot, py.theta_dot, rtol=0, atol=1e-9)
    scale = np.max(np.abs(py.command))
    np.testing.assert_allclose(ck.command, py.command, rtol=0, atol=1e-9 * scale)
