"""The kernel's tree solve of the step (kernel/src/tree.cpp, schur.cpp) against dense algebra.

The step matrix :math:`H = M(q) + \\mathrm{diag}(d) + X` (X: the springs' and
structural damping's constant part, coupled for ``beam2``/``beam2c``) is
factorised on the kinematic tree without forming M; here it is compared with a
dense solve of the same matrix built in Python from Pinocchio's ``crba`` (an
independent algorithm) and :func:`flexarm.integrator.implicit_spring_terms`, on
every link model. A step of 50 ms with implicit springs makes ``dt^2 K`` as large
as M, so that the couplings weigh in the comparison.

Bounds (docs/portability.md): a direct solve is checked a posteriori, by its own
residual. For :math:`H x = r` the error is :math:`H^{-1}(H x - r)`, so
:math:`|x - x^*| \\le \\|H^{-1}\\|_2 (\\|H x - r\\|_2 + \\rho)` with
:math:`\\rho = N\\,100\\,\\epsilon\\,(\\|H\\|_2 \\|x\\|_2 + \\|r\\|_2)` for the rounding of
the residual and of the dense reference; the residual itself must be at that
rounding level (a direct solve, no solver tolerance).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexarm import kernel as fk
from flexarm import kernel_record
from flexarm.adam.system import adam_system
from flexarm.integrator import SemiImplicitEuler, implicit_spring_terms
from flexarm.kkt import KKTSolver
from flexarm.state import SystemState

EPS = np.finfo(float).eps
pytestmark = pytest.mark.skipif(not fk.AVAILABLE, reason=f"no kernel: {fk.UNAVAILABLE_REASON}")
#: A long step: dt^2 K of the implicit springs as large as the inertias.
DT_COUPLED = 0.05

MODELS = {
    "paper": {},
    "beam": {"model": "beam"},
    "beam2": {"model": "beam2"},
    "beam2c": {"model": "beam2c"},
    "beam2 torsion": {"model": "beam2", "torsion": True},
    "precise": {"model": "precise", "segments": 2},
}


@pytest.fixture(scope="module", params=list(MODELS))
def system(request):
    return adam_system(**MODELS[request.param])


def _state(system, seed: int):
    rng = np.random.default_rng(seed)
    q = pin.integrate(system.model, system.q0, 0.1 * rng.standard_normal(system.nv))
    return q, rng.standard_normal(system.nv), rng


def _dense_H(system, q, d, dt: float, implicit: bool = True) -> np.ndarray:
    """M (crba, armature included) + diag(d) + X, X as the kernel's (dt C coupled, dt^2 K)."""
    M = pin.crba(system.model, system.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    _, extra = implicit_spring_terms(system.fmodel, system.nv, dt, True, implicit)
    return M + np.diag(d) + (0.0 if extra is None else extra)


def _rounding(K, z, rhs) -> float:
    return z.size * 100 * EPS * (np.linalg.norm(K, 2) * np.linalg.norm(z) + np.linalg.norm(rhs))


def _check_direct(K, z, rhs) -> None:
    """``z`` solves ``K z = rhs`` to rounding: residual and error bounds of the docstring."""
    rho = _rounding(K, z, rhs)
    residual = np.linalg.norm(K @ z - rhs)
    assert residual <= rho
    ref = np.linalg.solve(K, rhs)
    bound = np.linalg.norm(np.linalg.inv(K), 2) * (residual + rho)
    assert np.max(np.abs(z - ref)) <= bound
    assert bound < 1e-6 * np.max(np.abs(ref))  # the check keeps its power


def _factorised(system, seed: int):
    q, v, rng = _state(system, seed)
    kern = fk.StepKernel(system, DT_COUPLED, implicit_springs=True)
    kern.set_state(q, v)
    d = rng.uniform(0.0, 1.0, system.nv)
    kern._k.tree_factorize(d)
    return kern, _dense_H(system, q, d, DT_COUPLED), rng


def test_the_tree_solve_is_a_dense_solve_of_the_step_matrix(system):
    kern, H, rng = _factorised(system, 1)
    R = rng.standard_normal((system.nv, 11))  # more columns than one chunk (8)
    X = kern._k.tree_solve(R)
    for j in range(R.shape[1]):
        _check_direct(H, X[:, j], R[:, j])


def test_the_couplings_weigh_in_the_comparison():
    """beam2's dt^2 K couplings change the solve by far more than the bound."""
    system = adam_system(model="beam2")
    kern, H, rng = _factorised(system, 2)
    r = rng.standard_normal(system.nv)
    x = kern._k.tree_solve(r[:, None])[:, 0]
    _, extra = implicit_spring_terms(system.fmodel, system.nv, DT_COUPLED, True, True)
    couplings = extra - np.diag(np.diag(extra))
    assert np.count_nonzero(couplings) == 16  # flex-slope pairs, 2 planes x 2 links x 2 arms
    assert np.max(np.abs(x - np.linalg.solve(H - couplings, r))) > 1e-3 * np.max(np.abs(x))


def _kkt(H, A):
    m = A.shape[0]
    return np.block([[H, A.T], [A, np.zeros((m, m))]])


def test_the_step_kkt_with_zero_rows_is_the_reduced_dense_kkt(system):
    """The weld's rows at the state: ADAM's planar arms give two zero rows (dropped)."""
    kern, H, rng = _factorised(system, 3)
    st = SystemState(system, kern.q, kern.v)
    A = st.J_object[0] - st.J_object[1]
    zero = np.einsum("ij,ij->i", A, A) <= 1e-14 * max(1.0, np.max(np.einsum("ij,ij->i", A, A)))
    rhs, b = rng.standard_normal(system.nv), rng.standard_normal(6)
    x, mu, rank = kern._k.tree_kkt(rhs, A, b)
    keep = ~zero
    assert rank == keep.sum()
    np.testing.assert_array_equal(mu[zero], 0.0)
    _check_direct(_kkt(H, A[keep]), np.concatenate([x, mu[keep]]), np.concatenate([rhs, b[keep]]))


def test_dependent_rows_take_the_range_basis_and_the_minimum_norm_multiplier(system):
    """A row that is a combination of two others (consistent b): the eigen-basis branch.

    Reference: A = U S W^T (NumPy's SVD, rank r); the constraint is W_r^T x = S_r^-1 U_r^T b,
    a nonsingular KKT system in z = [x; S_r U_r^T mu], checked by the bound of the module
    docstring; mu itself must lie in the range of A (minimum norm) to rounding.
    """
    kern, H, rng = _factorised(system, 4)
    A = rng.standard_normal((4, system.nv))
    A = np.vstack([A, 2.0 * A[0] - A[1], np.zeros(system.nv)])  # dependent and zero rows
    b = A @ rng.standard_normal(system.nv)
    rhs = rng.standard_normal(system.nv)
    x, mu, rank = kern._k.tree_kkt(rhs, A, b)
    assert rank == 4
    U, s, Wt = np.linalg.svd(A)
    Ur, sr, Wr = U[:, :rank], s[:rank], Wt[:rank].T
    z = np.concatenate([x, sr * (Ur.T @ mu)])
    _check_direct(_kkt(H, Wr.T), z, np.concatenate([rhs, (Ur.T @ b) / sr]))
    left_null = U[:, rank:]
    assert np.max(np.abs(left_null.T @ mu)) <= 100 * EPS * A.shape[0] * np.linalg.norm(mu)


def _python_step(system, q, v, gain, cmd, direct: bool):
    """One SemiImplicitEuler step; its KKT system (zero rows dropped) and its solution z."""
    integ = SemiImplicitEuler(system, 1e-3, solver=None if direct else KKTSolver(residuals=False))
    st = SystemState(system, q, v)
    H, g, A, b = integ.step_system(st, None, gain, cmd)  # build, then solve
    integ.step(st, servo_gain=gain, velocity_command=cmd)
    keep = np.einsum("ij,ij->i", A, A) > 1e-14 * max(1.0, np.max(np.einsum("ij,ij->i", A, A)))
    K = _kkt(H, A[keep])
    rhs = np.concatenate([-g, b[keep]])
    return integ, st, K, rhs, keep


def test_the_tree_step_solves_the_python_steps_kkt_system_exactly(system):
    """One step from the same state, kernel (tree) and Python (dense Cholesky, Schur).

    Both solve H dv + A^T mu = dt f - (H - M) v, A dv = b - A v directly: the Python
    step's system (recorded) is solved by each to its rounding, by the a posteriori
    bound of the module docstring (the kernel's solve is of its own, equal-to-rounding
    system: the residual is allowed ten times the rounding term).
    """
    q, v, rng = _state(system, 5)
    gain = rng.uniform(0.5, 2.0, system.fmodel.n_theta)
    cmd = 0.1 * rng.standard_normal(gain.size)
    integ, st, K, rhs, keep = _python_step(system, q, v, gain, cmd, direct=True)
    kern = fk.StepKernel(system, 1e-3, implicit_springs=integ.implicit_springs)
    kern.set_state(q, v)
    mu = kern.advance(1, None, gain, cmd).impulse
    for z in (
        np.concatenate([st.v - v, integ.last_impulse[keep]]),
        np.concatenate([kern.v - v, mu[keep]]),
    ):
        rho = 10 * _rounding(K, z, rhs)
        residual = np.linalg.norm(K @ z - rhs)
        assert residual <= rho
        bound = np.linalg.norm(np.linalg.inv(K), 2) * (residual + rho)
        assert np.max(np.abs(z - np.linalg.solve(K, rhs))) <= bound
    np.testing.assert_array_equal(mu[~keep], 0.0)


def test_the_proxsuite_step_is_the_exact_step_to_its_own_residual(system):
    """The earlier step (kernel step_solver="proxsuite", Python solver=KKTSolver) stops
    at ProxSuite's eps_abs on its residual: it is within ||K^-1|| (||K z - rhs|| + rho)
    of the exact solution, and differs from the tree step."""
    q, v, rng = _state(system, 7)
    gain = rng.uniform(0.5, 2.0, system.fmodel.n_theta)
    cmd = 0.1 * rng.standard_normal(gain.size)
    integ, st, K, rhs, keep = _python_step(system, q, v, gain, cmd, direct=False)
    exact = np.linalg.solve(K, rhs)
    out = {}
    for solver in fk.STEP_SOLVERS:
        kern = fk.StepKernel(
            system, 1e-3, implicit_springs=integ.implicit_springs, step_solver=solver
        )
        kern.set_state(q, v)
        mu = kern.advance(1, None, gain, cmd).impulse
        out[solver] = np.concatenate([kern.v, mu[keep]])  # the earlier step's unknowns
    for z in (out["proxsuite"], np.concatenate([st.v, integ.last_impulse[keep]])):
        residual = np.linalg.norm(K @ z - rhs)
        bound = np.linalg.norm(np.linalg.inv(K), 2) * (residual + _rounding(K, z, rhs))
        assert np.max(np.abs(z - exact)) <= bound
    assert np.max(np.abs(out["tree"] - out["proxsuite"])) > 0.0


def test_couplings_across_branches_are_refused():
    """The tree solve needs X to couple a joint with its ancestors only (kernel's check)."""
    system = adam_system()
    fm = system.fmodel
    args = kernel_record._kernel_args(system, (1e-3, 0.2, True, True), (1e-10, 1e-7, 1000), "tree")
    K = args["K_ee"].copy()
    K[0, -1] = K[-1, 0] = 1.0  # arm 1's first deflection with arm 2's last
    with pytest.raises(fk._ext.KernelInputError, match="different branches"):
        fk._ext.StepKernel(**dict(args, K_ee=K))
    fk._ext.StepKernel(**dict(args, K_ee=K, step_solver="proxsuite"))  # the dense step takes it
    assert fm.n_e == K.shape[0]


def test_an_unknown_step_solver_is_an_input_error(adam):
    from flexarm import InvalidInputError

    with pytest.raises(InvalidInputError) as info:
        fk.StepKernel(adam, 1e-3, step_solver="dense")
    assert info.value.field == "step_solver"


def test_a_massless_leaf_body_is_factorised_as_the_dense_matrix(pendulum_pair):
    """Pendulums with a massless finger on a joint of its own (a body with no inertia and
    no child: tree.cpp gives it a zero reduced inertia of its own) solve as the dense H, at
    two states in turn (the second factorisation must not read the first one's blocks).

    Not among the fixture's systems: the two swings and three weld rows lock the chain
    (the rows are dependent), which the step tests above do not expect.
    """
    system = pendulum_pair(finger=True)
    leaves = set(range(1, system.model.njoints)) - set(system.model.parents[1:])
    assert any(system.model.inertias[j].mass == 0.0 for j in leaves)
    kern = fk.StepKernel(system, DT_COUPLED, implicit_springs=True)
    rng = np.random.default_rng(5)
    for seed in (11, 12):
        q, v, _ = _state(system, seed)
        kern.set_state(q, v)
        d = rng.uniform(0.1, 1.0, system.nv)
        kern._k.tree_factorize(d)
        H = _dense_H(system, q, d, DT_COUPLED)
        R = rng.standard_normal((system.nv, 3))
        X = kern._k.tree_solve(R)
        for j in range(R.shape[1]):
            _check_direct(H, X[:, j], R[:, j])
