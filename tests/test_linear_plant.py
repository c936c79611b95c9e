"""The section-6 experiment on the linear ZOH plant against the nonlinear closed chain."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexarm import InvalidInputError
from flexarm.cli import main
from flexarm.control.scenario.linear_plant import LinearPlant
from flexarm.control.scenario.run import CSV_COLUMNS, Experiment, run_experiment, write_csv
from flexarm.control.scenario.servo import VelocityServo
from flexarm.dynamics import forward_dynamics
from flexarm.linearize import linearize, rest_operating_point
from flexarm.state import SystemState

REPO = Path(__file__).resolve().parents[1]
#: The issue's small task: object moved by 1 mm, internal force 0.1 N, 3 s.
SMALL = Experiment(duration=3.0, motion_distance=1e-3, internal_force=0.1, internal_moment=0.0)


@pytest.fixture(scope="module")
def small_runs(adam):
    return (
        run_experiment(adam, "paper", SMALL, plant="linear"),
        run_experiment(adam, "paper", SMALL),
    )


def rms_ratio(a, b):
    return np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2))


def test_small_task_linear_matches_nonlinear(small_runs):
    lin, nonlin = small_runs
    np.testing.assert_array_equal(lin.t, nonlin.t)
    y_lin = lin.column("y_a") - lin.column("y_a")[0]
    y_non = nonlin.column("y_a") - nonlin.column("y_a")[0]
    assert np.max(np.abs(y_non)) > 0.9e-3  # the motion happened
    assert rms_ratio(y_lin, y_non) < 0.02
    assert np.max(np.abs(nonlin.column("F_rx"))) > 0.02  # the squeeze built up
    assert rms_ratio(lin.column("F_rx"), nonlin.column("F_rx")) < 0.02
    # The solver's internal force (linear output of eq. 22) follows the sensors.
    np.testing.assert_allclose(lin.f_r_solver[:, 0], lin.column("F_rx"), atol=2e-3)


def test_same_csv_columns(small_runs, tmp_path):
    lin, nonlin = small_runs
    assert lin.report.shape == nonlin.report.shape
    path = tmp_path / "linear.csv"
    write_csv(lin, path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == len(lin.t) + 1


def test_plant_rests_at_the_operating_point(adam):
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain, internal_force=[2.0, 0, 0, 0, 0, 0.1])
    plant = LinearPlant(adam, linearize(adam, point), 0.015)
    for _ in range(5):
        plant.step(point.velocity_command)
    assert np.max(np.abs(plant.x)) < 1e-12
    # The sensor output there is the nonlinear solve's.
    state = SystemState(adam, point.q)
    fd = forward_dynamics(state, gain * point.velocity_command)
    np.testing.assert_allclose(plant.hand_wrenches(point.velocity_command), fd.f_h, atol=1e-8)


def test_bad_plant_name(adam):
    with pytest.raises(InvalidInputError, match="plant"):
        run_experiment(adam, "paper", SMALL, plant="matlab")
    with pytest.raises(InvalidInputError, match="linearization"):
        LinearPlant(adam, None, 0.015)


def test_reproduce_linear_plant(tmp_path, capsys):
    exp_files = ("paper.csv", "integral.csv", "fig8.png")
    assert main(["reproduce", "--plant", "linear", "--quiet", "--out", str(tmp_path)]) == 0
    for name in exp_files:
        assert (tmp_path / name).is_file()
    with open(tmp_path / "integral.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    # The integral law reaches its 10 N target on the linear plant too.
    f_rx = np.array([float(r[CSV_COLUMNS.index("F_rx")]) for r in rows[1:]])
    np.testing.assert_allclose(f_rx[-30:].mean(), 10.0, rtol=1e-3)


# ----------------------------------------------------------------- any law, any task
@pytest.fixture(scope="module")
def ur5_example():
    """The UR5 example (gravity compensation, velocity feed-forward, 3-component wrenches)."""
    from flexarm.control.config import build_pair, load_config

    config = load_config(REPO / "examples" / "ur5_pair.toml")
    return config, build_pair(config)


def _ur5_run(ur5_example, plant="nonlinear", eps=1.0, controller=None, **changes):
    """The UR5 task, 0.3 s, its inputs (motion, internal wrench) scaled by ``eps``."""
    config, pair = ur5_example
    exp = config.experiment
    scaled = {
        key: tuple(eps * np.asarray(getattr(exp, key), dtype=float))
        for key in ("internal_force", "internal_moment")
    }
    direction = tuple(np.sign(eps or 1.0) * np.asarray(exp.motion_direction, dtype=float))
    changes = {"duration": 0.3, **changes}
    exp = dataclasses.replace(
        exp,
        motion_distance=abs(eps) * exp.motion_distance,
        motion_direction=direction,
        **scaled,
        **changes,
    )
    return run_experiment(
        pair.system, config.law, exp, servo=pair.servo, plant=plant, controller=controller
    )


@pytest.mark.parametrize("wrap", [False, True], ids=["builtin object", "user subclass"])
def test_the_builtin_law_as_controller_is_the_builtin_linear_run_bit_for_bit(ur5_example, wrap):
    """With gravity compensation its torque g_theta(q) enters through w = L tau: one loop,
    the same operations on the same inputs, whichever way the law is given."""
    from .test_compliant import WrappedLaw

    config, pair = ur5_example
    ref = _ur5_run(ur5_example, "linear")
    law = config.experiment.controller(pair.system, pair.servo.gain, config.law)
    res = _ur5_run(ur5_example, "linear", controller=WrappedLaw(law) if wrap else law)
    for field in ("report", "h", "z", "command", "configurations", "f_r_solver"):
        np.testing.assert_array_equal(getattr(res, field), getattr(ref, field))


@pytest.mark.parametrize("share", [0.0, 0.5], ids=["velocity", "half as torque"])
def test_a_law_written_on_the_interface_runs_on_the_linear_plant(adam, share):
    """Eq. (29) re-derived reproduces the built-in law on the linear plant; the part of it
    sent as a torque Lambda d passes through w = L tau (Gamma_tau) as the command would."""
    from .test_law import PaperLaw

    exp = dataclasses.replace(Experiment(), duration=0.4, motion_duration=0.3)
    gain = VelocityServo.adam().gain
    ref = run_experiment(adam, "paper", exp, plant="linear")
    res = run_experiment(adam, "paper", exp, plant="linear", controller=PaperLaw(exp, gain, share))
    # As on the rigid plant (tests/test_law.py): two formulations' rounding, through the loop.
    np.testing.assert_allclose(res.h, ref.h, rtol=0, atol=1e-9 * 10.0)
    np.testing.assert_allclose(res.z, ref.z, rtol=0, atol=1e-12)


def test_a_joint_torque_enters_as_the_generalised_force_it_is(adam):
    """Gamma_tau (ZOH of (A, E L)) against Gamma / Lambda, and H_tau against the closed-chain
    solve differenced in tau: tau = Lambda dtheta_c in eq. 24, so both must agree."""
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain, internal_force=[2.0, 0, 0, 0, 0, 0.1])
    lin = linearize(adam, point)
    plant = LinearPlant(adam, lin, 0.015)
    Gamma = plant.discrete.Gamma
    # Two matrix exponentials (scaling and squaring) of differently scaled input blocks:
    # their rounding, 1e-12 of |Gamma| (about 5000 eps; measured 2e-14 relative).
    scale = np.abs(Gamma).max()
    np.testing.assert_allclose(plant.torque_input * gain, Gamma, rtol=0, atol=1e-12 * scale)
    # The wrist wrenches are affine in tau: this central difference (d = 1 N m) is exact
    # but for the KKT solve's 1e-10 tolerance; H_u's own (linearize's fd_step = 1e-6 rad/s,
    # a torque step of Lambda_j 1e-6 N m) carries 1e-10 / (Lambda_j 1e-6) per column.
    state = SystemState(adam, point.q)
    H = np.empty((12, gain.size))
    for j in range(gain.size):
        d = np.zeros(gain.size)
        d[j] = 1.0
        up = forward_dynamics(state, point.joint_torques + d).f_h.reshape(12)
        down = forward_dynamics(state, point.joint_torques - d).f_h.reshape(12)
        H[:, j] = (up - down) / 2.0
    error = np.abs(lin.hand_torque - H).max(axis=0)
    assert np.all(error < 2 * 1e-10 / (gain * 1e-6)), error
    assert np.abs(H).max() > 0.5  # (a torque reaches the sensors: 1/m levers)
    np.testing.assert_allclose(lin.f_r_torque * gain, lin.f_r_input, rtol=1e-15, atol=0)


def test_the_ur5_difference_from_the_nonlinear_plant_is_of_second_order(ur5_example):
    """The UR5 example with gravity compensation, its inputs scaled by eps: the even part of
    linear minus nonlinear, D(eps) + D(-eps) - 2 D(0), shrinks by 4 when eps halves; the
    odd part is first order in eps, and it is the semi-implicit Euler's own error: it
    halves with the physics step (the linear plant is the exact ZOH of the limit)."""

    def diff(eps, **changes):
        lin = _ur5_run(ur5_example, "linear", eps, **changes)
        non = _ur5_run(ur5_example, "nonlinear", eps, **changes)
        return np.hstack([lin.z[:, :6] - non.z[:, :6], lin.h[:, 6:] - non.h[:, 6:]])

    D = {e: diff(e) for e in (0.0, 0.2, -0.2, 0.1, -0.1)}
    even = [np.abs(D[e] + D[-e] - 2 * D[0.0]).max(axis=0) for e in (0.2, 0.1)]
    odd = {1e-3: np.abs(D[0.1] - D[-0.1]).max(axis=0)}
    fine = {e: diff(e, physics_step=5e-4) for e in (0.1, -0.1)}
    odd[5e-4] = np.abs(fine[0.1] - fine[-0.1]).max(axis=0)
    for sl in (slice(0, 6), slice(6, 12)):  # positions [m], wrenches [N, N m]
        # Even: 4 (1 + O(eps^2)) (measured 4.00); +-12 % allows a quartic term 1/8 of it.
        assert 3.5 < even[0][sl].max() / even[1][sl].max() < 4.5
        # Odd: Euler's global error c1 dt + c2 dt^2: 2 (1 - O(dt)) (measured 2.04, 1.91).
        assert 1.6 < odd[1e-3][sl].max() / odd[5e-4][sl].max() < 2.4


def test_the_operating_point_is_the_closed_loops_rest(ur5_example):
    """With no input the linear plant stays where the rest start left the closed loop: its
    joint rates never exceed the residual the settling left (decaying from it); linearised
    at the joint-held statics instead, the loop would move to its own rest (cm/s)."""
    still = _ur5_run(ur5_example, "linear", eps=0.0, duration=1.0)
    assert still.rest.periods > 0  # gravity on the UR5: the start was not at rest
    assert np.abs(still.theta_dot).max() < 2 * still.rest.velocity
