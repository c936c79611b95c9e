"""The QP law (flexarm.control.laws.qp_law) on the limit scenario examples/panda_limits.toml.

Two flexible Pandas in a reduced-speed mode (20 % of the URDF's velocity limits)
carry a box 0.3 m in 3 s: under the pseudo-inverse hybrid law arm 1's wrist
(panda_joint7) passes its position limit and the elbows (panda_joint4) their
velocity limit. The QP law (with the file's [qp] options: a gentle position
bound and the plan re-timed ahead of the velocity limits) must keep every joint
inside its limits at every physics step (recorded by wrapping the integrator's
step on the Python path), give the pseudo-inverse command where no bound is
active (to the accuracy ProxSuite's tolerance guarantees), hold the internal
force within 2 % of its target, and report the task error it accepts instead.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.control import run_experiment
from flexarm.control.config.pair import build_pair, config_controller
from flexarm.control.config.qp_table import qp_factory
from flexarm.control.laws.interface import JointLimits, limit_excursions
from flexarm.control.laws.limits import PositionLimit, VelocityLimit, default_limits
from flexarm.control.laws.posture import joint_angles
from flexarm.control.laws.qp_law import BOUND_KINDS, QPHybridController
from flexarm.control.scenario import run_setup as plant_module
from flexarm.exceptions import InvalidInputError
from flexarm.integrator import SemiImplicitEuler, StepPeriod
from flexarm.joints import LIMIT_TOLERANCE

LIMITS_TOML = Path(__file__).resolve().parents[1] / "examples" / "panda_limits.toml"
#: The example's [qp] table.
QP_OPTIONS = {"position_gain": 0.02, "retime": True}


class RecordingEuler(SemiImplicitEuler):
    """The scenario's integrator, recording the actuated joints after every step."""

    trace: ClassVar[list] = []

    def step(self, state, *args, **kwargs):
        out = super().step(state, *args, **kwargs)
        fm = state.system.fmodel
        RecordingEuler.trace.append(
            (joint_angles(state.system, state.q), state.v[fm.theta_idx_v].copy())
        )
        return out

    def advance(self, state, n, tau=None, servo_gain=None, velocity_command=None, check=True):
        """The period step by step (``advance`` is its steps one by one, bit for bit:
        tests/test_python_step.py), each recorded."""
        f_r, c_max = np.zeros(6), 0.0
        for _ in range(n):
            f_r = self.step(state, tau, servo_gain, velocity_command, check)
            c_max = max(c_max, float(np.max(np.abs(state.closure_error()))))
        return StepPeriod(f_r, self.last_impulse, c_max)


@pytest.fixture(scope="module")
def pair():
    return build_pair(LIMITS_TOML)


@pytest.fixture(scope="module")
def limits(pair):
    return JointLimits.from_system(pair.system)


def _qp_always(system, gain, exp, law):
    """The file's QP law solving every sample (not only those with a bound to enforce)."""
    return qp_factory({**QP_OPTIONS, "always_solve": True})(system, gain, exp, law)


def _run(pair, controller, kernel="auto", **changes):
    cfg = pair.config
    if controller == "qp":
        controller = config_controller(cfg)  # with the file's [qp] options
    exp = dataclasses.replace(cfg.experiment, **changes)
    return run_experiment(
        pair.system, cfg.law, exp, servo=pair.servo, controller=controller, kernel=kernel
    )


@pytest.fixture(scope="module")
def pinv_run(pair):
    return _run(pair, None)


@pytest.fixture(scope="module")
def qp_steps(pair):
    """The QP law on the Python path, with every physics step recorded."""
    mp = pytest.MonkeyPatch()
    RecordingEuler.trace = []
    mp.setattr(plant_module, "SemiImplicitEuler", RecordingEuler)
    try:
        result = _run(pair, _qp_always, kernel="python")
    finally:
        mp.undo()
    theta, theta_dot = (np.array(x) for x in zip(*RecordingEuler.trace, strict=True))
    return result, theta, theta_dot


def test_the_example_runs_the_qp_law(pair, limits):
    assert pair.config.controller == "qp" and pair.config.qp_options == QP_OPTIONS
    # The reduced-speed mode: 20 % of the URDF's velocity limits (the Panda's 2.175 rad/s).
    j4 = limits.names.index("arm1_panda_joint4")
    assert limits.velocity[j4] == pytest.approx(0.2 * 2.175, rel=1e-12)


def test_the_pseudo_inverse_law_leaves_position_and_velocity_limits(pinv_run, limits):
    ex = limit_excursions(limits, pinv_run.theta, pinv_run.theta_dot)
    j7 = limits.names.index("arm1_panda_joint7")
    assert ex.position_count[j7] > 0 and ex.position_depth[j7] > 0.05  # [rad]
    j4 = [limits.names.index(f"arm{i}_panda_joint4") for i in (1, 2)]
    # Measured: 0.083 rad/s beyond a 0.435 rad/s limit.
    assert np.all(ex.velocity_count[j4] > 0) and np.all(ex.velocity_depth[j4] > 0.04)  # [rad/s]
    assert pinv_run.limit_violations.max() >= 1  # what the run reports


def test_the_qp_law_never_leaves_a_limit_at_any_physics_step(qp_steps, limits, pair):
    result, theta, theta_dot = qp_steps
    n_sub = pair.config.experiment.steps_per_sample()
    # Every step of the run, the settling before t = 0 included.
    assert theta.shape[0] == (result.rest.periods + result.t.size - 1) * n_sub
    ex = limit_excursions(limits, theta, theta_dot)
    assert np.all(ex.position_depth <= LIMIT_TOLERANCE), ex.position_depth
    assert not ex.velocity_count.any(), ex.velocity_depth
    assert result.limit_violations.max() == 0


def test_the_qp_law_reports_the_task_error_it_accepts(qp_steps, pinv_run):
    result = qp_steps[0]
    log = result.law_log
    assert all(col.shape == result.t.shape for col in log.values())
    assert log["qp_solved"].all()
    bound = log["active_bounds"] > 0
    assert bound.any()
    # Where a bound is active the task velocity gives way, and the pose error grows
    # beyond the pseudo-inverse law's.
    assert np.all(log["task_rate_error"][bound] > 0)
    pinv_err = np.linalg.norm(pinv_run.z[:, :3] - pinv_run.motion_target, axis=1)
    qp_err = np.linalg.norm(result.z[:, :3] - result.motion_target, axis=1)
    assert qp_err.max() > 2.0 * pinv_err.max()


def test_without_an_active_bound_the_qp_gives_the_pseudo_inverse_command(qp_steps):
    log = qp_steps[0].law_log
    free = log["active_bounds"] == 0
    assert free.sum() > 10
    # ProxSuite's tolerance bounds the difference (QPHybridController.accuracy), and
    # the issue asks for 1e-8 rad/s.
    assert np.all(log["command_change"][free] <= log["qp_accuracy"][free])
    assert np.all(log["command_change"][free] <= 1e-8)


def test_the_internal_force_stays_within_two_percent_of_the_target(qp_steps, pair):
    """Through the motion and the limits, once the 0 -> 10 N step has settled (0.27 s)."""
    result = qp_steps[0]
    target = pair.config.experiment.internal_wrench()[:3]
    settled = result.t >= 0.3
    err = np.linalg.norm(result.h[settled, 6:9] - target, axis=1)
    # Measured: 0.11 N, 1.1 % of 10 N (docs/controllers.md).
    assert err.max() <= 0.02 * np.linalg.norm(target)
    # The motion and the bounds add at most 2 % to the step's own response.
    still = _run(pair, "qp", kernel="python", motion_distance=0.0)
    swing = np.abs(result.h[:, 6] - still.h[:, 6]).max()
    assert swing <= 0.02 * np.linalg.norm(target)  # measured: 0.069 N


def test_the_plan_is_slowed_ahead_of_the_velocity_limits(qp_steps):
    log = qp_steps[0].law_log
    rate = log["plan_rate"]
    assert rate.min() < 0.8 and rate.max() == 1.0 and np.all(rate > 0)
    # Continuous: the filter changes the rate by little per sample (bandwidth 8 rad/s).
    assert np.abs(np.diff(rate)).max() < 0.02


def test_both_paths_run_the_qp_law_alike(qp_steps, pair):
    if not fk.AVAILABLE:
        pytest.skip(f"no kernel: {fk.UNAVAILABLE_REASON}")
    py = qp_steps[0]
    ck = _run(pair, _qp_always, kernel="compiled")
    # Paths agree to rounding per step; the QP's active set is the same, and the
    # commands agree to the QP's tolerance amplified by the loop.
    np.testing.assert_array_equal(ck.law_log["active_bounds"], py.law_log["active_bounds"])
    np.testing.assert_allclose(ck.z, py.z, rtol=0, atol=1e-7)
    np.testing.assert_allclose(ck.command, py.command, rtol=0, atol=1e-6)


def test_the_qp_is_an_inspectable_object(pair, limits):
    cfg = pair.config
    ctrl = QPHybridController.from_experiment(pair.system, pair.servo.gain, cfg.experiment, cfg.law)
    theta = joint_angles(pair.system, pair.system.q0)
    j7 = limits.names.index("arm1_panda_joint7")
    theta[j7] = limits.upper[j7] - 0.01  # inside the margin: must move back
    lo, hi, _, hi_kind = ctrl.bounds(theta, np.zeros(theta.size))
    assert hi[j7] < 0 and BOUND_KINDS[hi_kind[j7]] == "position"
    vmax = (1 - ctrl.velocity_margin) * limits.velocity
    np.testing.assert_array_less(-vmax - 1e-15, lo)
    np.testing.assert_array_less(hi, vmax + 1e-15)
    others = np.arange(theta.size) != j7
    assert np.all(lo[others] <= 0) and np.all(hi[others] >= 0)
    with pytest.raises(InvalidInputError, match="velocity_margin"):
        QPHybridController.from_experiment(
            pair.system, pair.servo.gain, cfg.experiment, cfg.law,
            limits=default_limits(velocity_margin=1.0),
        )  # fmt: skip
    with pytest.raises(InvalidInputError, match="position_gain"):
        QPHybridController.from_experiment(
            pair.system, pair.servo.gain, cfg.experiment, cfg.law,
            limits=default_limits(position_gain=0.0),
        )  # fmt: skip


def test_the_effort_bound_limits_the_servo_torque(pair, limits):
    cfg = pair.config
    ctrl = QPHybridController.from_experiment(
        pair.system, pair.servo.gain, cfg.experiment, cfg.law,
        limits=default_limits(effort_limits=True),
    )  # fmt: skip
    rng = np.random.default_rng(1)
    theta = joint_angles(pair.system, pair.system.q0)
    theta_dot = rng.uniform(-0.5, 0.5, theta.size)
    g = rng.uniform(-5, 5, theta.size)
    lo, hi, _, _ = ctrl.bounds(theta, theta_dot, g)
    gain = pair.servo.gain
    # Within the velocity/position box, the servo torque of each bound is within effort.
    for x in (lo, hi):
        tau = gain * (x - theta_dot) + g
        inside = np.abs(tau) <= limits.effort * (1 + 1e-12)
        at_box = (x == -(1 - ctrl.velocity_margin) * limits.velocity) | (
            x == (1 - ctrl.velocity_margin) * limits.velocity
        )
        assert np.all(inside | at_box)
    assert np.all(lo <= hi)


def test_a_configuration_names_the_controller(pair):
    bad = dataclasses.replace(pair.config, controller="nope")
    with pytest.raises(InvalidInputError, match="controller"):
        run_experiment(
            pair.system, bad.law, bad.experiment, servo=pair.servo, controller=bad.controller
        )


def test_skipping_the_solve_inside_the_box_changes_nothing_beyond_the_qp_tolerance(qp_steps, pair):
    py = qp_steps[0]  # solved at every sample
    fast = _run(pair, "qp", kernel="python")  # solved only where a bound may act
    np.testing.assert_array_equal(fast.law_log["active_bounds"], py.law_log["active_bounds"])
    assert np.all(fast.law_log["command_change"][fast.law_log["active_bounds"] == 0] == 0.0)
    # Per sample the two differ by at most the QP accuracy (<= 1e-8 rad/s); the loop
    # carries it over ~150 samples of a stable closed loop.
    np.testing.assert_allclose(fast.z, py.z, rtol=0, atol=1e-7)


def test_the_float_inside_test_decides_as_the_rate_box(pair, limits):
    """The skipped solve's float-math test is the rate box's own decision, NaN and inf included."""
    ctrl = QPHybridController.from_experiment(
        pair.system, pair.servo.gain, pair.config.experiment, pair.config.law
    )
    rng = np.random.default_rng(7)
    n = limits.lower.size
    span = np.where(np.isfinite(limits.upper - limits.lower), limits.upper - limits.lower, 6.0)
    mid = np.where(np.isfinite(limits.lower + limits.upper), 0.5 * (limits.lower + limits.upper), 0)

    def decisions(ctrl):
        agree = 0
        velocity, position = ctrl.limits.find(VelocityLimit), ctrl.limits.find(PositionLimit)
        still = np.zeros(n)
        for i in range(400):
            reach = 0.3 if i % 5 == 1 else 0.7  # well inside, or near and beyond the limits
            theta = mid + span * rng.uniform(-reach, reach, n)
            lo, hi, _, _ = ctrl.bounds(theta, still)
            c = rng.uniform(0.8, 1.2, n) * np.where(rng.random(n) < 0.5, lo, hi)
            if i % 4 == 0:  # on a bound exactly (not inside) or one ulp inside it
                j = rng.integers(n)
                c = 0.5 * (lo + hi)
                c[j] = (lo if i % 8 else hi)[j]
                if i % 16 == 0:
                    c[j] = np.nextafter(c[j], 0.5 * (lo[j] + hi[j]))
            if i % 5 == 1:
                c = lo + (hi - lo) * rng.uniform(0.01, 0.99, n)  # all inside
            if i % 4 == 2:  # a position bound inside the velocity box, c exactly on it
                vmax, k = velocity.rate_bound, position.rate_gain
                lower, upper = position.lower, position.upper
                j = rng.integers(n)
                edge, sign = (lower, 1.0) if i % 8 == 2 else (upper, -1.0)
                if np.isfinite(edge[j]):
                    theta[j] = edge[j] + sign * rng.uniform(0.01, 0.5) * vmax[j] / k
                    lo, hi, _, _ = ctrl.bounds(theta, still)
                    p_lo, p_hi = position.interval(theta, still, None)
                    c = lo + (hi - lo) * rng.uniform(0.01, 0.99, n)
                    c[j] = (p_lo if sign > 0 else p_hi)[j]
                    assert c[j] == (lo if sign > 0 else hi)[j]
            if i % 40 == 3:
                theta[rng.integers(n)] = rng.choice([np.nan, np.inf, -np.inf])
            if i % 40 == 5:
                c[rng.integers(n)] = np.nan
            with np.errstate(invalid="ignore"):
                lo, hi, _, _ = ctrl.bounds(theta, still)
                expected = bool(np.all((c > lo) & (c < hi)))
            assert ctrl.limits.inside(theta, still, None, c) == expected, (theta, c)
            agree += expected
        return agree

    assert decisions(ctrl) > 0  # some samples are inside, the others not
    # Unbounded joints (infinite position limits) and a new limits object (cache renewed).
    inf = np.full(n, np.inf)
    ctrl.joint_limits = dataclasses.replace(limits, lower=-inf, upper=inf)
    assert decisions(ctrl) > 0


def test_the_logged_pose_error_is_numpys_norm_bit_for_bit():
    """The QP law logs sqrt(e . e), the operations np.linalg.norm does on a vector."""
    import math

    rng = np.random.default_rng(3)
    for _ in range(200):
        e = rng.normal(size=12) * 10.0 ** rng.uniform(-12, 3)
        assert math.sqrt(e.dot(e)) == float(np.linalg.norm(e))
