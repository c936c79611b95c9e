"""The Python path's direct step (flexarm.python_step) against the reference system.

:class:`DirectStep` solves the step's KKT system on Pinocchio's tree; the reference
is :meth:`SemiImplicitEuler.step_system` solved by :class:`SchurKKTSolver` (dense
Cholesky, LAPACK). Both are exact to rounding, so they agree within the KKT
matrix's condition number times its size times the machine epsilon, of the
solution's scale. The rows' tests are checked against :func:`reduce_rows`.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.adam.system import adam_system
from flexarm.exceptions import InvalidInputError
from flexarm.integrator import SemiImplicitEuler, project_to_constraint
from flexarm.kkt import SchurKKTSolver, reduce_rows
from flexarm.python_step import DirectStep, _on_branches
from flexarm.row_certificate import RowCertificate
from flexarm.state import SystemState

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def planar_grasp():
    """ADAM with the planar grasp (x, y, rz): constrained directions without zero rows."""
    return adam_system(constrained=("x", "y", "rz"))


@pytest.fixture(scope="module")
def torsion():
    """``beam2`` links with torsion: stiff enough at 1 ms for implicit springs (dt^2 K)."""
    return adam_system(model="beam2", torsion=True)


@pytest.fixture(scope="module")
def friction_pair(pendulum_pair):
    """Two pendulums with URDF damping and Coulomb friction, welded about their axis only
    (their full weld's rows are dependent: rank 1)."""
    system = pendulum_pair(damping=0.3, friction=0.5, angle=0.4, constrained=("rx",))
    assert system.fmodel.joint_dynamics is not None
    return system


SYSTEMS = ["adam", "planar_grasp", "ur5_pair", "joint_pair", "torsion", "friction_pair"]


def moving_state(system, seed):
    """A state on the constraint with every coordinate moving (0.2 rad/s or m/s)."""
    rng = np.random.default_rng(seed)
    fm = system.fmodel
    q = system.q0.copy()
    q[fm.theta_idx_v] += 0.03 * rng.standard_normal(fm.n_theta)
    state = SystemState(system, q, 0.2 * rng.standard_normal(system.nv))
    project_to_constraint(state)
    return state, rng


@pytest.mark.parametrize("name", SYSTEMS)
def test_a_step_solves_the_reference_system(request, name):
    """Velocity change and impulse of the direct step = the reference KKT solve."""
    system = request.getfixturevalue(name)
    state, rng = moving_state(system, 1)
    n_th = system.fmodel.n_theta
    tau, gain = rng.standard_normal(n_th), rng.uniform(0.5, 2.0, n_th)
    command = 0.1 * rng.standard_normal(n_th)
    integ = SemiImplicitEuler(system, 1e-3)
    kkt = integ.step_system(state, tau, gain, command)
    ref = SchurKKTSolver().solve(kkt)
    v = state.v.copy()
    out = integ._direct.advance(state, 1, tau, gain, command, integ._q_next, False)
    assert out.steps == 1, "the direct step fell back to the reference system"
    v_next, impulse, f_r = state.v, out.impulse, out.f_r
    red = reduce_rows(kkt.A, kkt.b, 1e-7)
    K = np.block([[kkt.H, red.A.T], [red.A, np.zeros((red.rank, red.rank))]])
    scale = max(np.max(np.abs(ref.x)), np.max(np.abs(ref.multiplier)))
    tol = K.shape[0] * EPS * np.linalg.cond(K) * scale
    np.testing.assert_allclose(v_next - v, ref.x, rtol=0, atol=tol)
    np.testing.assert_allclose(impulse, ref.multiplier, rtol=0, atol=tol)
    expected_f_r = np.zeros(6)
    expected_f_r[system.constrained_idx] = ref.multiplier / 1e-3
    np.testing.assert_allclose(f_r, expected_f_r, rtol=0, atol=tol / 1e-3)


def test_the_implicit_springs_take_the_direct_step(torsion):
    """The stiff model's step matrix holds dt^2 K, and the step still runs on the tree."""
    integ = SemiImplicitEuler(torsion, 1e-3)
    assert integ.implicit_springs
    assert integ._direct.on_tree


@pytest.mark.parametrize("seed", range(4))
def test_the_kept_rows_are_those_of_reduce_rows(adam, seed):
    """Zero, tiny, dependent and independent rows: the same decision as reduce_rows."""
    rng = np.random.default_rng(seed)
    step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), None)
    n = adam.nv
    cases = {
        "independent": rng.standard_normal((6, n)),
        "zero rows": rng.standard_normal((6, n)) * np.array([1, 1, 0, 1, 0, 1])[:, None],
        "tiny row": rng.standard_normal((6, n)) * np.array([1, 1, 1e-9, 1, 1, 1])[:, None],
        "dependent": np.vstack([rng.standard_normal((5, n)), np.zeros((1, n))]),
    }
    cases["dependent"][5] = cases["dependent"][0] - 2.0 * cases["dependent"][3]
    for label, A in cases.items():
        kept = step.kept_rows(A)
        red = reduce_rows(A, np.zeros(6), 1e-7)
        if red.basis is not None:
            assert kept is None, label
            continue
        expected = np.arange(6) if red.rows is None else np.flatnonzero(red.rows)
        np.testing.assert_array_equal(np.arange(6)[kept.rows], expected, err_msg=label)
        np.testing.assert_array_equal(kept.A, red.A, err_msg=label)
        # Pinocchio's multiplier -f_r on the kept rows, scattered into f_r (zero elsewhere)
        lam = rng.standard_normal(expected.size)
        f_r = np.zeros(6)
        f_r[expected] = -lam
        np.testing.assert_array_equal(kept.S_f.dot(lam), f_r, err_msg=label)
        # the Baumgarte term: beta/dt times the kept directions of the closure
        c = rng.standard_normal(6)
        np.testing.assert_array_equal(kept.S_c.dot(c), step._c_gain * c[expected], err_msg=label)


def test_the_certificate_changes_no_bit_of_a_run(adam, monkeypatch):
    """Periods with the certificate = periods with the tests run every step, bit for bit,
    and the certificate answers most steps."""
    state, rng = moving_state(adam, 6)
    gain = rng.uniform(0.5, 2.0, adam.fmodel.n_theta)
    command = 0.1 * rng.standard_normal(adam.fmodel.n_theta)
    plain = SystemState(adam, state.q.copy(), state.v.copy())
    integ, integ_plain = SemiImplicitEuler(adam, 1e-3), SemiImplicitEuler(adam, 1e-3)
    tests = []
    tested = DirectStep._tested

    def counted(self, A):
        tests.append(1)
        return tested(self, A)

    monkeypatch.setattr(DirectStep, "_tested", counted)
    periods = [integ.advance(state, 10, None, gain, command) for _ in range(20)]
    certified = len(tests)
    assert certified < 20  # certified steps skip the tests
    monkeypatch.setattr(RowCertificate, "of", classmethod(lambda cls, A, kept, tol2: None))
    plain_periods = [integ_plain.advance(plain, 10, None, gain, command) for _ in range(20)]
    assert len(tests) - certified == 200
    np.testing.assert_array_equal(state.q, plain.q)
    np.testing.assert_array_equal(state.v, plain.v)
    for p, p_plain in zip(periods, plain_periods, strict=True):
        np.testing.assert_array_equal(p.f_r, p_plain.f_r)
        assert p.closure_max == p_plain.closure_max


def test_dependent_rows_step_on_the_reference_system(adam, monkeypatch):
    """Where the rows are dependent the step is the reference solve, bit for bit."""
    state, rng = moving_state(adam, 2)
    gain = rng.uniform(0.5, 2.0, adam.fmodel.n_theta)
    integ = SemiImplicitEuler(adam, 1e-3)
    kkt = integ.step_system(state, None, gain, None)
    ref = SchurKKTSolver(residuals=False).solve(kkt)
    v = state.v.copy()
    monkeypatch.setattr(DirectStep, "_rows_of", lambda self, A: None)
    integ.step(state, servo_gain=gain)
    np.testing.assert_array_equal(state.v, v + ref.x)
    np.testing.assert_array_equal(integ.last_impulse, ref.multiplier)


def test_a_coupling_across_the_arms_is_off_the_tree(adam):
    """Pinocchio's tree factorisation keeps couplings to ancestors only (ADAM: 0-6, 7-13)."""
    E = np.zeros((adam.nv, adam.nv))
    E[1, 2] = E[2, 1] = 1.0  # one arm, child and parent
    E[3, 3] = 2.0
    assert _on_branches(adam.model, E)
    E[1, 8] = E[8, 1] = 1.0  # across the two arms
    assert not _on_branches(adam.model, E)
    step = DirectStep(adam, 1e-3, 0.2, np.zeros(adam.nv), E)
    state, _ = moving_state(adam, 3)
    assert step.advance(state, 1, None, None, None, None, False).steps == 0


@pytest.mark.parametrize("name", ["adam", "ur5_pair", "friction_pair", "torsion"])
def test_a_period_is_its_steps_one_by_one(request, name):
    """advance(n) with the inputs held = n calls of step, bit for bit; its closure_max is the
    largest |c| after each step."""
    system = request.getfixturevalue(name)
    state, rng = moving_state(system, 4)
    n_th = system.fmodel.n_theta
    tau, gain = rng.standard_normal(n_th), rng.uniform(0.5, 2.0, n_th)
    command = 0.1 * rng.standard_normal(n_th)
    one = SystemState(system, state.q.copy(), state.v.copy())
    integ, integ_one = SemiImplicitEuler(system, 1e-3), SemiImplicitEuler(system, 1e-3)
    period = integ.advance(state, 7, tau, gain, command)
    closures = []
    for _ in range(7):
        f_r = integ_one.step(one, tau, gain, command)
        closures.append(np.max(np.abs(one.closure_error())))
    np.testing.assert_array_equal(state.q, one.q)
    np.testing.assert_array_equal(state.v, one.v)
    np.testing.assert_array_equal(period.f_r, f_r)
    np.testing.assert_array_equal(period.impulse, integ_one.last_impulse)
    assert period.closure_max == max(closures)


def test_a_period_takes_the_reference_step_where_the_rows_are_dependent(adam, monkeypatch):
    """The loop stops before a step whose rows fail the tests; that step is the reference
    solve and the loop goes on: the same as the steps one by one."""
    state, rng = moving_state(adam, 5)
    gain = rng.uniform(0.5, 2.0, adam.fmodel.n_theta)
    one = SystemState(adam, state.q.copy(), state.v.copy())
    integ = SemiImplicitEuler(adam, 1e-3)
    calls = []
    rows_of = DirectStep._rows_of

    def third_dependent(self, A):
        calls.append(1)
        return None if len(calls) == 3 else rows_of(self, A)

    monkeypatch.setattr(DirectStep, "_rows_of", third_dependent)
    period = integ.advance(state, 5, None, gain, None)
    assert len(calls) == 5  # steps 1, 2 direct, 3 refused (reference), 4, 5 direct
    monkeypatch.setattr(DirectStep, "_rows_of", rows_of)
    ref = SemiImplicitEuler(adam, 1e-3)
    for k in range(5):
        if k == 2:
            f_r = ref._reference_step(one, None, gain, None)
        else:
            f_r = ref.step(one, None, gain, None)
    np.testing.assert_array_equal(state.v, one.v)
    np.testing.assert_array_equal(state.q, one.q)
    np.testing.assert_array_equal(period.f_r, f_r)


@pytest.mark.parametrize("n", [-1, 2.0, True, "3"])
def test_a_period_of_a_wrong_length_is_refused(adam, n):
    state, _ = moving_state(adam, 6)
    with pytest.raises(InvalidInputError, match=r"^n: got"):
        SemiImplicitEuler(adam, 1e-3).advance(state, n)
