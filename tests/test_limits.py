"""The QP law's limits (flexarm.control.laws.limits): the built-in boxes, the rule, a user's limit.

The built-in limits are checked against the formulas of their docstrings and
their combination against the rate box the QP law computed before the limits
were objects (written out here: velocity box, position bound clipped into it,
effort bound clipped into both). A user's limit is added the way a law is
(subclass :class:`Limit`); its effect on the QP's command is checked against
the closed-form solution of the QP with one active bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.control import Experiment, VelocityServo
from flexarm.control.laws import (
    BOUND_KINDS,
    UNBOUNDED_RATE,
    EffortLimit,
    Limit,
    LimitList,
    LimitSetup,
    PositionLimit,
    VelocityLimit,
    default_limits,
)
from flexarm.control.laws.interface import (
    ControlSample,
    JointLimits,
    measure_task,
    task_jacobian,
)
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.control.laws.terms import Term
from flexarm.exceptions import InvalidInputError
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

EXP = Experiment()
SERVO = VelocityServo.adam()
EPS = np.finfo(float).eps


class Cap(Limit):
    """A user's limit: :math:`x_j \\le u` on one joint [rad/s]."""

    kind = "cap"

    def __init__(self, joint: int, upper: float):
        self.joint, self.upper = joint, upper

    def setup(self, law):
        self.n = law.servo_gain.size

    def interval(self, theta, theta_dot, sample_torque):
        upper = np.full(self.n, np.inf)
        upper[self.joint] = self.upper
        return np.full(self.n, -np.inf), upper


class Fixed(Limit):
    """A user's constant interval [rad/s] (any shape: bad ones are refused)."""

    def __init__(self, lower, upper, kind="fixed"):
        self.lower, self.upper, self.kind = lower, upper, kind

    def interval(self, theta, theta_dot, sample_torque):
        return self.lower, self.upper


@pytest.fixture(scope="module")
def joint_limits(adam):
    return JointLimits.from_system(adam)


@pytest.fixture(scope="module")
def setup(adam, joint_limits):
    return LimitSetup(joint_limits, EXP.control_period, SERVO.gain)


def _old_box(lim, theta, theta_dot, g, m_v=0.15, m_p=0.05, k_p=0.1, T=EXP.control_period):
    """The QP law's box before its limits were objects (velocity, position, effort)."""
    vmax = np.minimum((1.0 - m_v) * lim.velocity, UNBOUNDED_RATE)
    kind = np.where(np.isfinite(lim.velocity), 1, 0)
    k = k_p / T
    p_lo, p_hi = k * (lim.lower + m_p - theta), k * (lim.upper - m_p - theta)
    lo, hi = np.maximum(-vmax, p_lo), np.minimum(vmax, p_hi)
    lo, hi = np.minimum(lo, vmax), np.maximum(hi, -vmax)
    lo_kind, hi_kind = np.where(p_lo > -vmax, 2, kind), np.where(p_hi < vmax, 2, kind)
    if g is not None:
        e_lo = theta_dot + (-lim.effort - g) / SERVO.gain
        e_hi = theta_dot + (lim.effort - g) / SERVO.gain
        new_lo = np.clip(np.maximum(lo, e_lo), lo, hi)
        new_hi = np.clip(np.minimum(hi, e_hi), new_lo, hi)
        lo_kind, hi_kind = np.where(new_lo > lo, 3, lo_kind), np.where(new_hi < hi, 3, hi_kind)
        lo, hi = new_lo, new_hi
    return lo, hi, lo_kind, hi_kind


@pytest.mark.parametrize("effort", [False, True])
def test_the_default_limits_give_the_old_box_bit_for_bit(joint_limits, setup, effort):
    rng = np.random.default_rng(12)
    box = LimitList(default_limits(effort_limits=effort), setup)
    for _ in range(300):
        # Inside, near and beyond the position limits; effort bounds that bind.
        theta = rng.uniform(-1.05, 1.05, 6) * joint_limits.upper
        theta_dot = rng.uniform(-3.0, 3.0, 6)
        g = rng.uniform(-60.0, 60.0, 6) if effort else None
        new = box.bounds(theta, theta_dot, g)
        for a, b in zip(new, _old_box(joint_limits, theta, theta_dot, g), strict=True):
            np.testing.assert_array_equal(a, b)
        c = rng.uniform(-1.2, 1.2, 6) * np.where(rng.random(6) < 0.5, new[0], new[1])
        expected = bool(np.all((c > new[0]) & (c < new[1])))
        assert box.inside(theta, theta_dot, g, c) == expected


def test_the_built_in_intervals_are_their_formulas(joint_limits, setup):
    rng = np.random.default_rng(3)
    theta, theta_dot, g = rng.normal(size=(3, 6))
    v, p, e = VelocityLimit(0.2), PositionLimit(0.1, 0.5), EffortLimit()
    for limit in (v, p, e):
        limit.setup(setup)
    lim, T = joint_limits, EXP.control_period
    np.testing.assert_array_equal(v.interval(theta, theta_dot, g)[1], 0.8 * lim.velocity)
    np.testing.assert_array_equal(v.interval(theta, theta_dot, g)[0], -0.8 * lim.velocity)
    lo, hi = p.interval(theta, theta_dot, g)
    np.testing.assert_array_equal(lo, (0.5 / T) * ((lim.lower + 0.1) - theta))
    np.testing.assert_array_equal(hi, (0.5 / T) * ((lim.upper - 0.1) - theta))
    lo, hi = e.interval(theta, theta_dot, g)
    # Lambda (x - theta_dot) + g at the bounds is the effort limit (to rounding).
    np.testing.assert_allclose(SERVO.gain * (hi - theta_dot) + g, lim.effort, rtol=8 * EPS)
    np.testing.assert_allclose(SERVO.gain * (lo - theta_dot) + g, -lim.effort, rtol=8 * EPS)


def test_earlier_limits_win(setup):
    n = 6
    box = LimitList([Fixed(np.full(n, -1.0), np.full(n, 1.0), "a"), Fixed(np.full(n, 2.0),
                     np.full(n, 3.0), "b"), Fixed(np.full(n, -0.5), np.full(n, 0.25), "c")], setup)  # fmt: skip
    lo, hi, lo_kind, hi_kind = box.bounds(np.zeros(n), np.zeros(n))
    # "b" lies beyond "a": clipped onto a's upper bound, a point; "c" cannot move a point.
    np.testing.assert_array_equal(lo, 1.0)
    np.testing.assert_array_equal(hi, 1.0)
    assert box.kinds == (*BOUND_KINDS, "a", "b", "c")
    assert {box.kinds[k] for k in lo_kind} == {"b"} and {box.kinds[k] for k in hi_kind} == {"a"}
    assert not box.inside(np.zeros(n), np.zeros(n), None, np.full(n, 1.0))
    # Overlapping intervals: the intersection, each bound from the limit that set it.
    box = LimitList([Fixed(np.full(n, -1.0), np.full(n, 1.0), "a"), Fixed(np.full(n, -2.0),
                     np.full(n, 0.5), "b")], setup)  # fmt: skip
    lo, hi, lo_kind, hi_kind = box.bounds(np.zeros(n), np.zeros(n))
    np.testing.assert_array_equal(lo, -1.0)
    np.testing.assert_array_equal(hi, 0.5)
    assert box.kinds[lo_kind[0]] == "a" and box.kinds[hi_kind[0]] == "b"
    # No limit at all: the +-UNBOUNDED_RATE box.
    lo, hi, lo_kind, _ = LimitList([], setup).bounds(np.zeros(n), np.zeros(n))
    np.testing.assert_array_equal(hi, UNBOUNDED_RATE)
    assert not LimitList([], setup).inside(None, None, None, np.full(n, 2 * UNBOUNDED_RATE))


@pytest.fixture(scope="module")
def sample(adam):
    """A control sample of the ADAM pair at rest, 5 mm from its target."""
    state = SystemState(adam, closed_chain_equilibrium(adam).q)
    meas = measure_task(state, np.zeros((2, 6)))
    th = adam.fmodel.theta_idx_v
    z_d = meas.z + np.r_[0.005, -0.003, 0.0, np.zeros(9)]
    return ControlSample(
        0, 0.0, meas.z, meas.h, meas.rotation_object_to_world, task_jacobian(state),
        state.q[th], state.v[th], z_d, np.zeros(12), meas.h, JointLimits.from_system(adam),
        SERVO.gain, np.zeros((2, 6)), state,
    )  # fmt: skip


class Probe(Term):
    """A term that records the QP law's hold flag and the motion it is given."""

    kinds = ("feedforward_torque",)

    def feedforward_torque(self, step):
        self.step, self.held = step, self.hold
        return None


def test_a_users_limit_bounds_the_qp_command_as_the_closed_form_says(adam, sample):
    free = QPHybridController.from_experiment(adam, SERVO.gain, EXP)
    c = free.command(sample).velocity_command
    j = int(np.argmax(c))
    assert c[j] > 0.01  # [rad/s]: the 5 mm error moves this joint
    u = 0.5 * c[j]  # a bound that cuts its rate by half
    probe = Probe()
    law = QPHybridController.from_experiment(
        adam, SERVO.gain, EXP, limits=[*default_limits(), Cap(j, u)], extra_terms=[probe]
    )
    out = law.command(sample)
    x, qp = out.velocity_command, law.last_qp
    # min 1/2 (x - c)^T H (x - c) with x_j at its bound: x_f = c_f - H_ff^-1 H_fj (x_j - c_j)
    # on the free joints f. ProxSuite stops at a dual residual |H x + g + z| <= eps_abs, z = 0
    # on the free joints: |x_f - x_f*| <= sqrt(5) eps_abs / lambda_min(H_ff); the closed form
    # rounds to cond(H_ff) eps |x - c|.
    f = np.arange(6) != j
    H_ff = qp.H[np.ix_(f, f)]
    expected = c[f] - np.linalg.solve(H_ff, qp.H[f, j] * (x[j] - c[j]))
    lam = np.linalg.eigvalsh(H_ff)
    tol = np.sqrt(5) * law.eps_abs / lam[0] + 64 * EPS * lam[-1] / lam[0] * np.abs(x - c).max()
    np.testing.assert_allclose(x[f], expected, rtol=0, atol=tol)
    assert x[j] <= u and u - x[j] <= tol and np.abs(x - c).max() > 1e3 * tol  # the bound acts
    assert law.bound_kinds[qp.upper_kind[j]] == "cap" and law.last_solution.active[j]
    assert int(law.last_solution.active.sum()) == 1
    # The terms are held (a bound is active) once the sample's QP is solved: a task-rate
    # term's integral stops from the next sample on. The feed-forward terms come after
    # the solve and are given the QP's motion, its command less the force part.
    assert probe.hold and probe.held
    np.testing.assert_array_equal(probe.step.motion, x - law.last_output.force_part)
    assert probe.step.unconstrained is law.last_output.velocity_command


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: VelocityLimit(1.0), "velocity_margin"),
        (lambda: VelocityLimit(np.nan), "velocity_margin"),
        (lambda: VelocityLimit("wide"), "velocity_margin"),
        (lambda: PositionLimit(-0.1), "position_margin"),
        (lambda: PositionLimit(np.inf), "position_margin"),
        (lambda: PositionLimit(gain=0.0), "position_gain"),
        (lambda: PositionLimit(gain=np.nan), "position_gain"),
        (lambda: default_limits(effort_limits="yes"), "effort_limits"),
    ],
)
def test_bad_limit_parameters_are_named(make, field):
    with pytest.raises(InvalidInputError) as err:
        make()
    assert err.value.field == field


@pytest.mark.parametrize(
    ("limits", "field"),
    [
        (VelocityLimit(), "limits"),
        ([VelocityLimit(), "position"], "limits[1]"),
        ([Fixed(np.zeros(5), np.ones(5))], "limits[0].interval"),
        ([Fixed(np.full(6, np.nan), np.ones(6))], "limits[0].interval"),
        ([Fixed(np.zeros(6), "up")], "limits[0].interval"),
        ([Fixed(np.zeros(6), np.ones(6), kind=3)], "limits[0].kind"),
    ],
)
def test_a_bad_limit_is_named(adam, sample, limits, field):
    with pytest.raises(InvalidInputError) as err:
        law = QPHybridController.from_experiment(adam, SERVO.gain, EXP, limits=limits)
        law.command(sample)
    assert err.value.field == field


def test_a_limit_belongs_to_one_law(adam):
    limits = default_limits()
    QPHybridController.from_experiment(adam, SERVO.gain, EXP, limits=limits)
    with pytest.raises(InvalidInputError) as err:
        QPHybridController.from_experiment(adam, SERVO.gain, EXP, limits=limits)
    assert err.value.field == "limits[0]"


def test_the_law_reads_its_limits_back(adam):
    law = QPHybridController.from_experiment(
        adam, SERVO.gain, EXP, limits=default_limits(0.2, 0.01, 0.3, effort_limits=True)
    )
    assert (law.velocity_margin, law.position_margin, law.position_gain) == (0.2, 0.01, 0.3)
    assert law.effort_limits
    bare = QPHybridController.from_experiment(adam, SERVO.gain, EXP, limits=[])
    assert bare.velocity_margin is None and not bare.effort_limits
    np.testing.assert_array_equal(bare.limits.velocity_bound, UNBOUNDED_RATE)
