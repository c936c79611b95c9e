"""The inertia feed-forward (flexarm.control.laws.inertia_feedforward) of the hybrid and QP laws.

The torque is checked against Pinocchio's recursive Newton-Euler algorithm (an
algorithm other than the CRBA mass matrix the feed-forward multiplies), its
planned acceleration against its two limits (a plan at rest, and a still arm
with a change of planned velocity), and its effect on the fast limit scenario
``examples/panda_limits_fast.toml`` (the URDF's own velocity limits), where it
must shrink the internal-force swing.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm.control import Experiment, run_experiment
from flexarm.control.config.loader import parse_config
from flexarm.control.config.pair import build_pair
from flexarm.control.laws.interface import (
    ControlSample,
    JointLimits,
    limit_excursions,
    task_jacobian,
)
from flexarm.control.laws.limits import default_limits
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.exceptions import InvalidInputError
from flexarm.kernel_law import LAW_ENV
from flexarm.state import SystemState

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def pair():
    return build_pair(EXAMPLES / "panda_limits_fast.toml")


@pytest.fixture(scope="module")
def law(pair):
    exp = dataclasses.replace(pair.config.experiment, inertia_feedforward=True)
    return exp.controller(pair.system, pair.servo.gain, pair.config.law)


def _sample(pair, law, v, z_dot, z_dot_next) -> ControlSample:
    """A control sample at the grasp configuration with velocity ``v`` (task fields unused)."""
    system = pair.system
    state = SystemState(system, system.q0, v)
    J = task_jacobian(state)
    th = system.fmodel.theta_idx_v
    z = np.zeros(12)
    return ControlSample(
        0, 0.1, z, z, np.eye(3), J, state.q[th], state.v[th], z, z_dot, z,
        JointLimits.from_system(system), law.servo_gain, None, state, None, None, z_dot_next,
    )  # fmt: skip


def _planned_velocity(rng) -> np.ndarray:
    z_dot = np.zeros(12)
    z_dot[:3] = rng.normal(size=3) * 0.3  # [m/s], the position-controlled rows
    z_dot[6:] = rng.normal(size=6)  # force-controlled rows: S must drop them
    return z_dot


def test_the_torque_is_newton_euler_of_the_planned_acceleration(pair, law):
    rng = np.random.default_rng(3)
    system = pair.system
    v = rng.normal(size=system.nv) * 0.2
    sample = _sample(pair, law, v, _planned_velocity(rng), _planned_velocity(rng))
    acc = law.inertia.acceleration(sample, law._pinv)
    tau = law.inertia_torque(sample, None, None)  # the hybrid law feeds the plan forward
    a = np.zeros(system.nv)
    a[system.fmodel.theta_idx_v] = acc
    data = system.model.createData()
    q = sample.state.q
    rnea = pin.rnea(system.model, data, q, np.zeros(system.nv), a)
    rnea = rnea - pin.computeGeneralizedGravity(system.model, data, q)
    expected = rnea[system.fmodel.theta_idx_v]
    # Two algorithms' rounding: about n_v operations on |M| |a| and the gravity
    # torque (subtracted from RNEA's), 100 eps each.
    M = sample.state.M
    scale = np.abs(M).max() * np.abs(a).max() * system.nv + np.abs(rnea).max()
    np.testing.assert_allclose(tau, expected, rtol=0, atol=100 * EPS * scale)


def test_a_plan_at_rest_asks_for_no_torque(pair, law):
    rng = np.random.default_rng(5)
    z_dot = np.zeros(12)
    z_dot[6:] = rng.normal(size=6)  # only force-controlled rows: S z_dot = 0
    sample = _sample(pair, law, rng.normal(size=pair.system.nv), z_dot, z_dot)
    assert law.inertia.acceleration(sample, law._pinv) is None
    assert law.inertia_torque(sample, None, None) is None


def test_a_still_arm_gets_the_change_of_the_planned_rate(pair, law):
    """With v = 0 the predicted configuration is the sampled one: J^+ S dz / T_s exactly."""
    rng = np.random.default_rng(11)
    z_dot, z_dot_next = _planned_velocity(rng), _planned_velocity(rng)
    sample = _sample(pair, law, np.zeros(pair.system.nv), z_dot, z_dot_next)
    acc = law.inertia.acceleration(sample, law._pinv)
    S = law.selection
    J_pinv = law._pinv(sample.task_jacobian)
    expected = J_pinv @ (S * (z_dot_next - z_dot)) / law.control_period
    # Two products with J^+ differenced, against one: rounding of |J^+| |S z_dot| / T_s.
    scale = np.abs(J_pinv).max() * np.abs(S * z_dot).sum() * 12 / law.control_period
    np.testing.assert_allclose(acc, expected, rtol=0, atol=100 * EPS * scale)


def _swing(pair, controller, inertia: bool) -> float:
    """Largest |F_rx| difference from the same run without motion [N]."""
    exp = dataclasses.replace(pair.config.experiment, inertia_feedforward=inertia)
    still = dataclasses.replace(exp, motion_distance=0.0)
    args = dict(servo=pair.servo, controller=controller)
    run = run_experiment(pair.system, pair.config.law, exp, **args)
    ref = run_experiment(pair.system, pair.config.law, still, **args)
    return float(np.abs(run.h[:, 6] - ref.h[:, 6]).max())


@pytest.mark.parametrize(("controller", "factor"), [(None, 2.0), ("qp", 1.4)])
def test_it_shrinks_the_internal_force_swing_of_the_fast_motion(pair, controller, factor):
    # Measured (docs/controllers.md): 18.2 -> 4.7 N with the pseudo-inverse law and
    # 33.0 -> 18.3 N with the QP law; the physics, not rounding, sets these margins.
    off, on = _swing(pair, controller, False), _swing(pair, controller, True)
    assert on * factor < off, (off, on)


def test_without_motion_it_changes_nothing(pair, monkeypatch):
    # Both runs on the Python law: the compiled law does not run the inertia feed-forward,
    # and with the posture task it agrees with the Python law to rounding, not bit for bit.
    monkeypatch.setenv(LAW_ENV, "0")
    exp = dataclasses.replace(pair.config.experiment, motion_distance=0.0, duration=0.3)
    runs = [
        run_experiment(
            pair.system,
            pair.config.law,
            dataclasses.replace(exp, inertia_feedforward=on),
            servo=pair.servo,
        )
        for on in (False, True)
    ]
    np.testing.assert_array_equal(runs[0].h, runs[1].h)
    np.testing.assert_array_equal(runs[0].theta, runs[1].theta)


def test_it_is_off_by_default():
    assert Experiment().inertia_feedforward is False


@pytest.mark.parametrize("value", [1, "yes", None])
def test_a_bad_switch_is_named(value):
    with pytest.raises(InvalidInputError, match="inertia_feedforward"):
        Experiment(inertia_feedforward=value)


def test_a_configuration_switch_is_named(pair):
    import tomllib

    data = tomllib.loads((EXAMPLES / "panda_limits_fast.toml").read_text())
    data["task"]["inertia_feedforward"] = "on"
    with pytest.raises(InvalidInputError, match=r"task\.inertia_feedforward"):
        parse_config(data, EXAMPLES)


def test_the_compliant_grasp_runs_it():
    """The compliant plant gives the law its sampled state and next planned velocity: the
    feed-forward acts while the plan moves, not after it, and without a motion changes nothing."""
    from flexarm.adam.system import adam_system
    from flexarm.contact import ContactParameters
    from flexarm.control.scenario.compliant import CompliantGrasp

    system = adam_system()
    grasp = CompliantGrasp(ContactParameters(friction_coefficient=1.0), pre_roll=0.1)  # held
    exp = Experiment(duration=0.45, motion_duration=0.3, velocity_feedforward=True)
    runs = {}
    for move in (0.0, 0.1):
        for on in (False, True):
            changed = dataclasses.replace(exp, inertia_feedforward=on, motion_distance=move)
            runs[move, on] = run_experiment(system, "integral", changed, plant=grasp).base
    np.testing.assert_array_equal(runs[0.0, False].h, runs[0.0, True].h)
    run = runs[0.1, True]
    torque = np.abs(run.feedforward_torque).max(axis=1)
    during = run.t < exp.motion_duration - exp.control_period
    after = run.t > exp.motion_duration  # the plan at rest at this sample and the next
    assert np.all(torque[during][1:] > 0.0) and np.all(torque[after] == 0.0)
    assert not np.array_equal(run.h, runs[0.1, False].h)


def _slow_wrist_motion(pair, inertia: bool):
    """The example's pair moving 0.3 m sideways in 3 s: arm 1's wrist runs into its limit."""
    return dataclasses.replace(
        pair.config.experiment,
        inertia_feedforward=inertia,
        motion_direction=(0.0, 1.0, 0.0),
        motion_duration=3.0,
        duration=4.0,
    )


def _qp(position_gain):
    def factory(system, gain, exp, law):
        return QPHybridController.from_experiment(
            system, gain, exp, law, limits=default_limits(position_gain=position_gain)
        )

    return factory


def test_the_qp_law_feeds_forward_its_own_predicted_command(pair):
    """Free of bounds it is the plan's torque; at the wrist's bound it shrinks the swing."""
    exp = _slow_wrist_motion(pair, True)
    run_args = dict(servo=pair.servo, controller=_qp(0.1))
    seen = []

    class Probe(QPHybridController):
        def command(self, sample):
            out = super().command(sample)
            free = self.last_solution.active.sum() == 0 and self.predictor.inside
            if sample.k >= 0 and free:
                planned = self.inertia.acceleration(sample, self._pinv)
                if planned is not None:
                    th = self.system.fmodel.theta_idx_v
                    M = sample.state.M[np.ix_(th, th)]
                    # (c + T a - c) / T against a: eps |c| / T_s per entry, through M's rows.
                    c = np.abs(self.last_output.velocity_command).max()
                    bound = 4 * EPS * (c / self.control_period) * np.abs(M).sum(axis=1).max()
                    plan = self.inertia.torque(sample.state, planned)
                    seen.append((out.feedforward_torque, plan, bound))
            return out

    run_experiment(
        pair.system,
        pair.config.law,
        exp,
        servo=pair.servo,
        controller=lambda s, g, e, law: Probe.from_experiment(s, g, e, law),
    )
    assert len(seen) > 50
    for tau, plan, bound in seen:
        np.testing.assert_allclose(tau, plan, rtol=0, atol=bound + 4 * EPS * np.abs(plan).max())
    ex = limit_excursions(
        JointLimits.from_system(pair.system),
        *(lambda r: (r.theta, r.theta_dot))(
            run_experiment(pair.system, pair.config.law, exp, servo=pair.servo)
        ),
    )
    assert ex.position_count.sum() > 0  # the pseudo-inverse law leaves the wrist's limit
    off = _swing_of(pair, _slow_wrist_motion(pair, False), run_args)
    on = _swing_of(pair, exp, run_args)
    # Measured: 2.23 N -> 0.55 N (docs/controllers.md); asked: a third.
    assert 3.0 * on < off, (off, on)


def test_with_a_gentle_position_bound_the_swing_stays_within_two_percent(pair):
    """position_gain 0.02: the internal force stays within 2 % of the 10 N target."""
    exp = _slow_wrist_motion(pair, True)
    run_args = dict(servo=pair.servo, controller=_qp(0.02))
    run = run_experiment(pair.system, pair.config.law, exp, **run_args)
    assert run.law_log["active_bounds"].max() > 0 and run.limit_violations.max() == 0
    target = pair.config.experiment.internal_wrench()[0]
    settled = run.t >= 0.3  # the 0 -> 10 N step has settled (within 2 % from 0.27 s)
    # Measured: 0.125 N off the run without motion, 0.13 N off the target.
    assert np.abs(run.h[settled, 6] - target).max() <= 0.02 * target
    assert _swing_of(pair, exp, run_args) <= 0.02 * target


def _swing_of(pair, exp, run_args) -> float:
    run = run_experiment(pair.system, pair.config.law, exp, **run_args)
    still = dataclasses.replace(exp, motion_distance=0.0)
    ref = run_experiment(pair.system, pair.config.law, still, **run_args)
    return float(np.abs(run.h[:, 6] - ref.h[:, 6]).max())


def test_outside_the_loop_the_term_gives_no_torque(pair, law):
    """update_measured without a control sample: no plan to feed forward (None)."""
    rng = np.random.default_rng(9)
    sample = _sample(pair, law, np.zeros(pair.system.nv), _planned_velocity(rng), None)
    out = law.update_measured(
        sample.measurement, sample.task_jacobian, sample.z_desired, sample.h_desired,
        state=sample.state,
    )  # fmt: skip
    assert out.feedforward_torque is None
    assert law.inertia_torque(sample, None, None) is None  # no next planned velocity
