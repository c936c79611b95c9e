"""Terms of the hybrid law (flexarm.control.laws.terms): a user's terms, order, checks.

A user's term is added the way a law is: subclass :class:`Term`. Its effect on
the command is checked against what eqs. (27)-(29) say it must be, computed
here independently (NumPy's pseudo-inverse, the task rates by hand): a task-rate
bias ``b`` moves the command by :math:`J^{+}b`, a joint rate ``d`` by ``d``, a
fed-forward joint damping is :math:`-D\\dot\\theta` and leaves the command alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.control import Experiment, SymmetricHybridController, VelocityServo, run_experiment
from flexarm.control.laws import (
    FrictionFeedforward,
    GravityCompensation,
    InertiaFeedforward,
    PositionIntegral,
    PostureTerm,
    Term,
    VelocityFeedforward,
)
from flexarm.control.laws.interface import ControlSample, JointLimits, measure_task, task_jacobian
from flexarm.exceptions import InvalidInputError
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

EXP = Experiment()
EPS = np.finfo(float).eps
SERVO = VelocityServo.adam()


class JointDamping(Term):
    """A user's feed-forward torque: :math:`-D\\dot\\theta` at the sample [N m]."""

    kinds = ("feedforward_torque",)

    def __init__(self, damping):
        self.damping = np.asarray(damping, dtype=float)

    def feedforward_torque(self, step):
        return -self.damping * step.sample.theta_dot


class TaskBias(Term):
    """A user's constant task rate ``b`` [m/s, rad/s]."""

    kinds = ("task_rate",)

    def __init__(self, bias):
        self.bias = bias

    def task_rate(self, step):
        return self.bias


class JointBias(Term):
    """A user's constant joint rate ``d`` [rad/s], recording what it was given."""

    kinds = ("joint_rate",)
    needs_state = True

    def __init__(self, rate):
        self.rate = rate

    def joint_rate(self, step):
        self.seen = step
        return self.rate


class ConstantTorque(Term):
    """A user's torque [N m], at the sample and fed forward."""

    kinds = ("sample_torque", "feedforward_torque")

    def __init__(self, torque):
        self.torque = torque

    def sample_torque(self, state):
        return self.torque

    def feedforward_torque(self, step):
        return self.torque


@pytest.fixture(scope="module")
def sample(adam):
    """A control sample of the ADAM pair at rest, 5 mm and 3 N from its targets, moving."""
    rng = np.random.default_rng(4)
    state = SystemState(adam, closed_chain_equilibrium(adam).q, rng.normal(size=adam.nv) * 0.1)
    meas = measure_task(state, np.zeros((2, 6)))
    th = adam.fmodel.theta_idx_v
    z_d = meas.z + np.r_[0.005 * rng.normal(size=3), np.zeros(9)]
    h_d = meas.h + 3.0 * rng.normal(size=12)
    return ControlSample(
        0, 0.0, meas.z, meas.h, meas.rotation_object_to_world, task_jacobian(state),
        state.q[th], state.v[th], z_d, np.zeros(12), h_d, JointLimits.from_system(adam),
        SERVO.gain, np.zeros((2, 6)), state,
    )  # fmt: skip


def _law(adam, terms=None, cls=SymmetricHybridController, **kwargs):
    return EXP.controller(adam, SERVO.gain, "integral", cls=cls, extra_terms=terms or [], **kwargs)


def test_a_task_rate_term_moves_the_command_by_the_pseudo_inverse_of_its_rate(adam, sample):
    rng = np.random.default_rng(8)
    bias = np.r_[rng.normal(size=6) * 0.01, np.zeros(6)]
    plain, biased = _law(adam), _law(adam, [TaskBias(bias)])
    a, b = plain.law_output(sample), biased.law_output(sample)
    # The task rate is S K_zp e_z + b, formed as the law forms it.
    np.testing.assert_array_equal(b.task_rate, (plain.selection * plain.K_zp) * a.z_error + bias)
    J_pinv = np.linalg.pinv(sample.task_jacobian)
    expected = J_pinv @ bias
    # The law's V S^-1 U^T and NumPy's pinv come from one SVD and differ by the rounding
    # of their products, at most a few eps of |V| S^-1 |U|^T per entry; each product with
    # a rate adds 12 terms, and the force part is added to both commands.
    U, sv, Vt = np.linalg.svd(sample.task_jacobian, full_matrices=False)
    bound = (np.abs(Vt.T) / sv) @ np.abs(U.T)
    rate = np.abs(a.task_rate) + np.abs(bias)
    tol = 64 * EPS * (bound @ rate) + 4 * EPS * np.abs(a.force_part)
    assert np.all(np.abs(b.velocity_command - a.velocity_command - expected) <= tol)
    assert np.abs(expected).max() > 1e3 * tol.max()  # a strong check
    np.testing.assert_array_equal(b.force_part, a.force_part)  # the force part does not see it


def test_a_joint_rate_term_is_added_to_the_command(adam, sample):
    d = np.linspace(-0.01, 0.02, adam.fmodel.n_theta)
    term = JointBias(d)
    plain, law = _law(adam), _law(adam, [term])
    a, b = plain.law_output(sample), law.law_output(sample)
    assert b.posture_part is d  # the sum of the joint-rate terms: this one's
    np.testing.assert_array_equal(b.velocity_command, a.velocity_command + d)
    assert term.seen.state is sample.state and term.seen.sample is sample
    np.testing.assert_array_equal(term.seen.z_error, a.z_error)
    assert law.needs_state and not plain.needs_state


def test_a_fed_forward_joint_damping_is_its_torque_and_leaves_the_command(adam, sample):
    D = np.full(adam.fmodel.n_theta, 2.5)  # [N m s/rad]
    plain, law = _law(adam), _law(adam, [JointDamping(D)])
    a, b = plain.command(sample), law.command(sample)
    np.testing.assert_array_equal(b.feedforward_torque, -D * sample.theta_dot)
    assert a.feedforward_torque is None
    np.testing.assert_array_equal(b.velocity_command, a.velocity_command)


def test_a_sample_torque_term_is_the_laws_sample_torque(adam, sample):
    tau = np.linspace(-1.0, 1.0, adam.fmodel.n_theta)  # [N m]
    law = _law(adam, [ConstantTorque(tau), ConstantTorque(2 * tau)])
    assert law.uses_sample_torque and not _law(adam).uses_sample_torque
    np.testing.assert_array_equal(law.sample_torque(sample.state), tau + 2 * tau)
    np.testing.assert_array_equal(law.command(sample).feedforward_torque, tau + 2 * tau)
    with pytest.raises(InvalidInputError) as err:
        _law(adam, [ConstantTorque(np.zeros(3))]).sample_torque(sample.state)
    assert err.value.field == "terms[2].sample_torque"


@pytest.mark.parametrize("kernel", ["python", "compiled"] if fk.AVAILABLE else ["python"])
def test_a_users_term_runs_in_the_loop(adam, kernel):
    """The run's feed-forward column is the term's -D theta_dot at every sample, on both paths."""
    D = np.full(adam.fmodel.n_theta, 2.5)
    exp = dataclasses.replace(EXP, duration=0.3)

    def factory(system, gain, experiment, law):
        return experiment.controller(system, gain, law, extra_terms=[JointDamping(D)])

    res = run_experiment(adam, "integral", exp, controller=factory, kernel=kernel)
    np.testing.assert_array_equal(res.feedforward_torque, -D * res.theta_dot)
    assert np.abs(res.feedforward_torque).max() > 1e-3  # the arms move: a torque [N m]


def test_terms_sum_in_list_order(adam, sample):
    """(S K_zp e_z + a) + b: the second term added to the first's sum, bit for bit."""
    rng = np.random.default_rng(2)
    a, b = (np.r_[rng.normal(size=6), np.zeros(6)] * 10.0 ** rng.uniform(-17, 0, 12) for _ in "ab")
    law = _law(adam, [TaskBias(a), TaskBias(b)])
    out = law.law_output(sample)
    base = (law.selection * law.K_zp) * out.z_error
    np.testing.assert_array_equal(out.task_rate, (base + a) + b)


def test_the_experiment_builds_its_terms_in_the_order_of_the_old_sums(adam):
    exp = dataclasses.replace(
        EXP,
        velocity_feedforward=True,
        K_zi=2.0,
        posture_gain=1.0,
        gravity_compensation=True,
        friction_feedforward=True,
        inertia_feedforward=True,
    )
    law = exp.controller(adam, SERVO.gain, "integral", extra_terms=[TaskBias(np.zeros(12))])
    kinds = [type(t) for t in law.terms.terms]
    assert kinds == [
        VelocityFeedforward,
        PositionIntegral,
        PostureTerm,
        GravityCompensation,
        FrictionFeedforward,
        InertiaFeedforward,
        TaskBias,
    ]
    # ADAM: 3 joints per arm (no posture task) and no joint dynamics (no friction term).
    active = [type(t) for t in law.terms.terms if t.active]
    assert PostureTerm not in active and FrictionFeedforward not in active
    assert law.uses_sample_torque and law.needs_state
    plain = EXP.controller(adam, SERVO.gain, "paper")  # the paper's scenario: nothing active
    assert not (plain.needs_state or plain.uses_sample_torque or plain.terms.has_task_terms)


def test_the_default_terms_are_the_posture_task(adam):
    law = SymmetricHybridController(adam, SERVO.gain, EXP.selection, 4.0, 0.4, 0.015)
    assert [type(t) for t in law.terms.terms] == [PostureTerm]
    none = SymmetricHybridController(adam, SERVO.gain, EXP.selection, 4.0, 0.4, 0.015, terms=[])
    assert none.terms.terms == ()


class NotATerm:
    kinds = ("task_rate",)


class BadKinds(Term):
    kinds = ("torque",)


@pytest.mark.parametrize(
    ("terms", "field"),
    [
        (PostureTerm(), "terms"),
        ("posture", "terms"),
        ([NotATerm()], "terms[0]"),
        ([PostureTerm(), 3.0], "terms[1]"),
        ([BadKinds()], "terms[0].kinds"),
    ],
)
def test_a_term_that_is_not_a_term_is_named(adam, terms, field):
    with pytest.raises(InvalidInputError) as err:
        SymmetricHybridController(adam, SERVO.gain, EXP.selection, 4.0, 0.4, 0.015, terms=terms)
    assert err.value.field == field


def test_a_term_belongs_to_one_law(adam):
    term = PositionIntegral(1.0)
    SymmetricHybridController(adam, SERVO.gain, EXP.selection, 4.0, 0.4, 0.015, terms=[term])
    with pytest.raises(InvalidInputError) as err:
        SymmetricHybridController(adam, SERVO.gain, EXP.selection, 4.0, 0.4, 0.015, terms=[term])
    assert err.value.field == "terms[0]"
    with pytest.raises(InvalidInputError) as err:
        EXP.controller(adam, SERVO.gain, extra_terms=TaskBias(np.zeros(12)))
    assert err.value.field == "extra_terms"


@pytest.mark.parametrize(
    ("term", "field"),
    [
        (TaskBias(np.zeros(6)), "terms[2].task_rate"),
        (TaskBias(np.full(12, np.nan)), "terms[2].task_rate"),
        (TaskBias("fast"), "terms[2].task_rate"),
        (JointBias(np.zeros(5)), "terms[2].joint_rate"),
        (JointBias(np.r_[np.zeros(5), np.inf]), "terms[2].joint_rate"),
        (ConstantTorque(np.zeros(2)), "terms[2].feedforward_torque"),
        (ConstantTorque(np.full(6, np.nan)), "terms[2].feedforward_torque"),
    ],
)
def test_a_users_bad_contribution_is_named(adam, sample, term, field):
    law = _law(adam, [term])  # after the experiment's PositionIntegral and PostureTerm
    with pytest.raises(InvalidInputError) as err:
        law.command(sample)
    assert err.value.field == field


def test_a_term_that_needs_the_state_asks_for_it(adam, sample):
    law = _law(adam, [JointBias(np.zeros(6))])
    with pytest.raises(InvalidInputError) as err:
        law.update_measured(
            sample.measurement, sample.task_jacobian, sample.z_desired, sample.h_desired
        )
    assert err.value.field == "state" and "JointBias" in str(err.value)
