"""The per-system memo (:mod:`flexarm.system_cache`) and the set-up answers kept in it.

Each answer the memo keeps is compared with a fresh computation (its private function,
past the memo) bit for bit: the memo returns the very numbers it computed, and each
computation is deterministic, so exact equality is the tolerance. Then the memo is
shown not to be stale: another input, or an input edited in place (``q0``, the joint
limits, the gravity, the armature), is a new answer, again the fresh one.
"""

from __future__ import annotations

import gc

import numpy as np
import pinocchio as pin
import pytest

from flexarm import system_cache
from flexarm.adam.system import adam_system
from flexarm.control.laws.interface import JointLimits, task_jacobian
from flexarm.control.laws.posture import _theta_q_indices, theta_q_indices
from flexarm.control.laws.task_kinematics import jacobian_rank, rest_jacobian_rank
from flexarm.control.scenario.experiment import (
    _arm_reaches,
    _theta_names,
    check_workspace,
    theta_names,
)
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.joints import bounded_joints
from flexarm.kernel_record import _kernel_args, _system_args
from flexarm.state import SystemState
from flexarm.statics import _equilibrium, closed_chain_equilibrium
from flexarm.step_springs import _highest_frequency, highest_spring_frequency
from flexarm.system_cache import MAX_ENTRIES, clear_system_memo, system_memo
from flexarm.workspace import workspace_position


class _Owner:
    """Something the memo can hold weakly (any system stands in for it)."""


@pytest.fixture()
def system():
    """A fresh ADAM pair of this test's own (some tests edit it in place)."""
    return adam_system()


def test_an_answer_is_computed_once_per_key():
    owner, calls = _Owner(), []

    def compute():
        calls.append(1)
        return object()

    first = system_memo(owner, ("a", 1), compute)
    assert system_memo(owner, ("a", 1), compute) is first and len(calls) == 1
    assert system_memo(owner, ("a", 2), compute) is not first and len(calls) == 2
    assert system_memo(_Owner(), ("a", 1), compute) is not first  # another owner: its own


def test_a_failed_computation_keeps_nothing():
    owner, calls = _Owner(), []

    def fails():
        calls.append(1)
        raise RuntimeError("no answer")

    for _ in range(2):
        with pytest.raises(RuntimeError):
            system_memo(owner, "k", fails)
    assert len(calls) == 2


def test_entries_die_with_their_owner_and_stay_bounded():
    gc.collect()  # earlier tests' unreachable systems leave the memo now, not below
    owner = _Owner()
    system_memo(owner, "k", lambda: 1)
    assert owner in system_cache._MEMO
    n = len(system_cache._MEMO)
    del owner
    gc.collect()
    assert len(system_cache._MEMO) == n - 1  # no strong reference kept
    many = _Owner()
    for i in range(3 * MAX_ENTRIES):
        system_memo(many, i, lambda: None)
        assert len(system_cache._MEMO[many]) <= MAX_ENTRIES
    clear_system_memo(many)
    assert many not in system_cache._MEMO


def _same(a, b) -> None:
    """Bit-for-bit equality of two answers (arrays, tuples of them, numbers)."""
    if isinstance(a, tuple | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    else:
        assert a == b


def test_the_memo_gives_the_fresh_answers(adam):
    """Every set-up answer kept per system against its computation past the memo."""
    eq = closed_chain_equilibrium(adam)
    _same(tuple(eq), tuple(_equilibrium(adam, adam.q0, 1e-11, 50)))
    assert highest_spring_frequency(adam) == _highest_frequency(adam, adam.q0)
    args = _kernel_args(adam, (1e-3, 0.2, True, False), (1e-10, 1e-7, 1000), "tree")
    for name, value in _system_args(adam).items():
        _same(args[name], value)
    fresh = JointLimits._read(adam)
    limits = JointLimits.from_system(adam)
    _same([limits.lower, limits.upper, limits.velocity, limits.effort], [
        fresh.lower, fresh.upper, fresh.velocity, fresh.effort,
    ])  # fmt: skip
    assert limits.names == fresh.names
    _same(theta_q_indices(adam), _theta_q_indices(adam))
    assert theta_names(adam) == _theta_names(adam)
    _same(rest_jacobian_rank(adam), jacobian_rank(task_jacobian(SystemState(adam))))
    p = workspace_position(SystemState(adam, eq.q)).z[:3]
    check_workspace(adam, QuinticTrajectory(p, p, 0.0, 1.0), eq.q)  # keeps the reaches
    kept = system_memo(adam, ("arm_reach", eq.q.tobytes()), lambda: pytest.fail("not kept"))
    _same(kept, _arm_reaches(adam, eq.q))


def test_answers_are_the_callers_own(system):
    """A caller that edits what it was given does not edit the next caller's answer."""
    eq = closed_chain_equilibrium(system)
    kept = eq.q.copy()
    eq.q[:] = 0.0
    eq.f_r[:] = 0.0
    again = closed_chain_equilibrium(system)
    _same(again.q, kept)
    assert np.any(again.f_r != 0.0)
    with pytest.raises(ValueError):  # the memo's arrays are read-only
        JointLimits.from_system(system).upper[0] = 0.0


def test_another_input_is_another_answer(system):
    """Another start or tolerance of the statics, another posture of the springs."""
    fm = system.fmodel
    default = closed_chain_equilibrium(system)
    q = system.q0.copy()
    q[fm.e_idx_q[0]] += 1e-4  # another start of the same statics
    _same(tuple(closed_chain_equilibrium(system, q)), tuple(_equilibrium(system, q, 1e-11, 50)))
    loose = closed_chain_equilibrium(system, tol=1e6)  # [N]: q0 itself is within it
    assert loose.iterations == 1 < default.iterations
    _same(tuple(loose), tuple(_equilibrium(system, system.q0, 1e6, 50)))
    dq = np.zeros(system.nv)
    dq[fm.theta_idx_v[1]] = 0.3  # the elbow elsewhere
    bent = pin.integrate(system.model, system.q0, dq)
    assert highest_spring_frequency(system, bent) == _highest_frequency(system, bent)


def test_inputs_edited_in_place_are_asked_afresh(system):
    """q0, the gravity, the armature and the joint limits are part of the keys that read them."""
    model, fm = system.model, system.fmodel
    before = closed_chain_equilibrium(system)
    omega = highest_spring_frequency(system)
    JointLimits.from_system(system)
    e = fm.e_idx_q[0]
    system.q0[e] += 1e-4  # a deflection of q0: the statics start elsewhere
    _same(
        tuple(closed_chain_equilibrium(system)), tuple(_equilibrium(system, system.q0, 1e-11, 50))
    )
    system.q0[e] -= 1e-4
    model.gravity = pin.Motion(np.array([0.0, 0.0, -2.0 * 9.81, 0.0, 0.0, 0.0]))
    heavier = closed_chain_equilibrium(system)
    assert not np.array_equal(heavier.q, before.q)
    _same(tuple(heavier), tuple(_equilibrium(system, system.q0, 1e-11, 50)))
    armature = model.armature.copy()
    armature[fm.e_idx_v] += 0.01  # [kg m^2]: the deflections' inertia (the joints' drop out)
    model.armature = armature
    assert highest_spring_frequency(system) != omega
    assert highest_spring_frequency(system) == _highest_frequency(system, system.q0)
    upper = model.upperPositionLimit.copy()
    j = int(theta_q_indices(system)[0])
    upper[j] = upper[j] - 0.1
    model.upperPositionLimit = upper  # theta_q_indices()[0] is the first actuated joint's
    assert (
        JointLimits.from_system(system).upper[0] == upper[j] == JointLimits._read(system).upper[0]
    )


def test_inertias_edited_in_place_are_asked_afresh(system):
    """Masses set on ``model.inertias`` (a payload, as ArmModel.set_payload does on its own
    model): the statics, the spring frequency and the kernel's model archive are fresh."""
    model = system.model
    tree = (1e-3, 0.2, True, False), (1e-10, 1e-7, 1000), "tree"
    before = closed_chain_equilibrium(system)
    omega = highest_spring_frequency(system)
    archive = _kernel_args(system, *tree)["model"]
    for j in range(1, model.njoints):  # every body 1.5 times heavier (massless ones stay so)
        body = model.inertias[j]
        model.inertias[j] = pin.Inertia(1.5 * body.mass, body.lever, 1.5 * body.inertia)
    heavier = closed_chain_equilibrium(system)
    assert not np.array_equal(heavier.q, before.q)
    _same(tuple(heavier), tuple(_equilibrium(system, system.q0, 1e-11, 50)))
    assert highest_spring_frequency(system) != omega
    assert highest_spring_frequency(system) == _highest_frequency(system, system.q0)
    fresh = _kernel_args(system, *tree)["model"]
    assert fresh != archive
    assert fresh == _system_args(system)["model"]


def test_a_limit_edited_between_runs_is_the_next_runs(system):
    """A velocity limit edited in place before the next run is that run's (a fresh read),
    in the law's limits and in the result's bounds."""
    from flexarm.control import Experiment, run_experiment
    from flexarm.control.scenario.result import _theta_bounds

    exp = Experiment(duration=0.05)
    run_experiment(system, "paper", exp)
    before = JointLimits.from_system(system)
    system.model.velocityLimit = 0.5 * system.model.velocityLimit  # [rad/s], in place
    run_experiment(system, "paper", exp)
    after = JointLimits.from_system(system)
    np.testing.assert_array_equal(after.velocity, JointLimits._read(system).velocity)
    assert not np.array_equal(after.velocity, before.velocity)
    _same(_theta_bounds(system), bounded_joints(system.model, system.fmodel.theta_idx_v))
