"""Gravity compensation of the servo and controller (off by default), and the servo's
armature check."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import InvalidInputError
from flexarm.control import Experiment, SymmetricHybridController, VelocityServo, run_experiment
from flexarm.control.laws.gravity_compensation import GravityCompensation
from flexarm.control.laws.posture import PostureTerm
from flexarm.state import SystemState

REPO = Path(__file__).resolve().parents[1]


def _controller(system, on):
    n = system.fmodel.n_theta
    terms = [PostureTerm(), *([GravityCompensation()] if on else [])]
    return SymmetricHybridController(
        system, np.full(n, 10.0), [1.0] * 6 + [0.0] * 6, 4.0, 0.4, 0.01, terms=terms
    )


def _energy_rounding(model, q) -> float:
    r"""Bound on the rounding of Pinocchio's potential energy at ``q`` [J].

    :math:`U = -\sum_i m_i\, g \cdot c_i`: each body's term rounds to a few ulp
    of :math:`m_i |g| |c_i|`, and the sum to ``njoints`` ulp of their total.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    g = np.linalg.norm(model.gravity.linear)
    terms = [
        model.inertias[i].mass * g * np.linalg.norm(data.oMi[i].act(model.inertias[i].lever))
        for i in range(1, model.njoints)
    ]
    return 4 * model.njoints * np.finfo(float).eps * float(np.sum(terms))


def test_feedforward_is_the_gradient_of_gravity_energy(ur5_pair):
    r"""g_theta(q) against a central difference of the potential energy on the manifold.

    The difference errs by at most :math:`\epsilon_U/h` (the energy's rounding,
    :func:`_energy_rounding`) plus its truncation :math:`h^2|U^{(3)}|/6`, estimated by
    Richardson as :math:`|D(2h) - D(h)|/3` and counted twice.
    """
    system = ur5_pair
    rng = np.random.default_rng(2)
    dv = np.zeros(system.nv)
    dv[system.fmodel.theta_idx_v] = rng.uniform(-0.2, 0.2, system.fmodel.n_theta)
    q = pin.integrate(system.model, system.q0, dv)
    state = SystemState(system, q)
    g = _controller(system, True).feedforward_torque(state)
    model, data = system.model, system.model.createData()
    h = 1e-5

    def central(k, step):
        e = np.zeros(system.nv)
        e[k] = step
        up = pin.computePotentialEnergy(model, data, pin.integrate(model, q, e))
        down = pin.computePotentialEnergy(model, data, pin.integrate(model, q, -e))
        return (up - down) / (2 * step)

    fd = np.array([central(k, h) for k in system.fmodel.theta_idx_v])
    fd_2h = np.array([central(k, 2 * h) for k in system.fmodel.theta_idx_v])
    bound = _energy_rounding(model, q) / h + 2 * np.abs(fd_2h - fd) / 3
    assert np.all(np.abs(g - fd) <= bound), (g - fd, bound)
    assert np.max(bound) < 1e-6 * np.abs(g).max()  # a strong check
    assert np.abs(g).max() > 1.0  # a 3-D arm carries gravity torque
    np.testing.assert_array_equal(_controller(system, False).feedforward_torque(state), 0.0)


def test_adam_joints_carry_no_gravity_torque(adam):
    """ADAM's joints are vertical: the option is a no-op there (hence off by default)."""
    g = _controller(adam, True).feedforward_torque(SystemState(adam))
    np.testing.assert_allclose(g, 0.0, atol=1e-12)


def test_servo_torque_adds_gravity():
    servo = VelocityServo.adam()
    cmd, vel, g = np.full(6, 0.2), np.full(6, 0.1), np.arange(6.0)
    np.testing.assert_allclose(
        servo.torque(cmd, vel, g), servo.gain * (cmd - vel) + g, rtol=1e-14, atol=1e-15
    )
    with pytest.raises(InvalidInputError):
        servo.torque(cmd, vel, g[:3])


def test_servo_armature_mismatch_refused(ur5_pair):
    n = ur5_pair.fmodel.n_theta
    wrong = VelocityServo(np.full(n, 100.0), np.full(n, 0.2), np.full(n, 0.02), np.full(n, 2e-5))
    exp = dataclasses.replace(Experiment(), duration=0.03, motion_distance=0.01)
    with pytest.raises(InvalidInputError) as err:
        run_experiment(ur5_pair, "integral", exp, servo=wrong)
    assert err.value.field == "servo.armature"


@pytest.mark.parametrize(
    "change",
    [
        {"gravity_compensation": True},
        {"motion_direction": (1.0, 0.0, 0.0)},
        {"internal_force": (0.1, 0.0, 0.0), "internal_moment": (0.0, 0.0, 0.01)},
    ],
    ids=["gravity_compensation", "motion_direction", "three components"],
)
def test_the_linear_plant_runs_the_generic_task_fields(adam, change):
    """The generic task fields linearise like the rest: on the issue's small task (1 mm,
    0.1 N) the linear plant follows the nonlinear one as closely as on the paper's scenario
    (the linearisation error is second order: about 1 mm / 0.3 m of the response, the 2 %
    bound of tests/test_linear_plant.py has a tenfold margin)."""
    exp = Experiment(
        duration=1.0, motion_distance=1e-3, motion_duration=0.8, internal_force=0.1,
        internal_moment=0.0,
    )  # fmt: skip
    exp = dataclasses.replace(exp, **change)
    lin = run_experiment(adam, "paper", exp, plant="linear")
    non = run_experiment(adam, "paper", exp)
    travel = non.z[:, :3] - non.z[0, :3]
    assert np.linalg.norm(travel[-1]) > 0.5e-3  # the motion happened
    for a, b in ((lin.z[:, :3] - lin.z[0, :3], travel), (lin.h[:, 6:12], non.h[:, 6:12])):
        rms = np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2))
        assert rms < 0.02, (change, rms)


def test_the_term_is_a_sample_torque_that_needs_the_state(ur5_pair):
    """GravityCompensation (a sample torque) is Pinocchio's g(q) on the actuated joints."""
    law = _controller(ur5_pair, True)
    assert law.uses_sample_torque and law.needs_state
    assert not _controller(ur5_pair, False).uses_sample_torque
    state = SystemState(ur5_pair)
    g = pin.computeGeneralizedGravity(ur5_pair.model, ur5_pair.model.createData(), state.q)
    np.testing.assert_array_equal(law.sample_torque(state), g[ur5_pair.fmodel.theta_idx_v])
    assert _controller(ur5_pair, False).sample_torque(state) is None
