"""KKTSolver (ProxSuite, rank-revealing row reduction) and SchurKKTSolver (the direct
solve of the step) against dense linear algebra."""

from __future__ import annotations

import numpy as np
import proxsuite
import pytest

from flexarm import FlexarmError, InvalidInputError, SolverError
from flexarm.kkt import KKTSolver, KKTSystem, SchurKKTSolver, reduce_rows

EPS = np.finfo(float).eps


def _spd(rng, n, cond=50.0):
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Q @ np.diag(np.geomspace(1.0, cond, n)) @ Q.T


def _problem(rng, n, m, rank=None):
    H = _spd(rng, n)
    g = rng.standard_normal(n)
    rank = m if rank is None else rank
    A = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))
    x0 = rng.standard_normal(n)
    return H, g, A, A @ x0  # b in the range of A


def _check_kkt(sol, kkt):
    r"""``sol`` against a dense LU solve of the (nonsingular) KKT matrix K, within
    what ProxSuite's stopping test leaves: with :math:`z = [x; \lambda]` and its
    residual :math:`r = K z - \mathrm{rhs}` (the solver stops at eps_abs = 1e-10 on
    it, not at zero), :math:`z - z_{ref} = K^{-1} r`, so
    :math:`|z - z_{ref}| \le \|K^{-1}\|_2 (\|r\|_2 + \rho)` where
    :math:`\rho = N\,100\,\epsilon\,(\|K\|_2 \|z\|_2 + \|\mathrm{rhs}\|_2)`
    covers the rounding of r itself and of the LU solve (N = n + m unknowns).
    """
    K, rhs = kkt.matrix(), kkt.rhs()
    ref = np.linalg.solve(K, rhs)
    z = np.concatenate([sol.x, sol.multiplier])
    rho = z.size * 100 * EPS * (np.linalg.norm(K, 2) * np.linalg.norm(z) + np.linalg.norm(rhs))
    bound = np.linalg.norm(np.linalg.inv(K), 2) * (np.linalg.norm(K @ z - rhs) + rho)
    assert np.max(np.abs(z - ref)) <= bound
    assert bound < 1e-6 * np.max(np.abs(ref))  # the check keeps its power


@pytest.mark.parametrize("n, m", [(6, 1), (12, 5), (20, 6), (30, 12)])
def test_full_rank_matches_dense_solve(n, m):
    rng = np.random.default_rng(n * 100 + m)
    solver = KKTSolver()
    for _ in range(3):  # the same solver, warm-started from the previous problem
        kkt = KKTSystem(*_problem(rng, n, m))
        sol = solver.solve(kkt)
        _check_kkt(sol, kkt)
        assert sol.rank == m
        assert sol.primal_residual < 1e-9 and sol.dual_residual < 1e-8
        assert sol.inconsistency < 1e-10


def test_matrix_and_rhs():
    rng = np.random.default_rng(1)
    H, g, A, b = _problem(rng, 5, 2)
    kkt = KKTSystem(H, g, A, b)
    K = kkt.matrix()
    assert K.shape == (7, 7)
    np.testing.assert_array_equal(K[:5, :5], H)
    np.testing.assert_array_equal(K[:5, 5:], A.T)
    np.testing.assert_array_equal(K[5:, :5], A)
    np.testing.assert_array_equal(K[5:, 5:], 0.0)
    np.testing.assert_array_equal(kkt.rhs(), np.concatenate([-g, b]))


@pytest.mark.parametrize("n, m, rank", [(10, 6, 4), (14, 6, 3), (8, 4, 1)])
def test_rank_deficient_consistent_gives_min_norm_multiplier(n, m, rank):
    rng = np.random.default_rng(n + m + rank)
    kkt = KKTSystem(*_problem(rng, n, m, rank))
    sol = KKTSolver().solve(kkt)
    assert sol.rank == rank
    # The KKT matrix is singular; x is unique and lstsq gives the min-norm lambda.
    ref = np.linalg.lstsq(kkt.matrix(), kkt.rhs(), rcond=1e-12)[0]
    np.testing.assert_allclose(sol.x, ref[:n], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[:n])))
    np.testing.assert_allclose(
        sol.multiplier, ref[n:], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[n:]))
    )
    # Min-norm: the multiplier lies in the range of A.
    U = np.linalg.svd(kkt.A)[0]
    left_null = U[:, rank:]
    np.testing.assert_allclose(left_null.T @ sol.multiplier, 0.0, atol=1e-8)
    assert sol.inconsistency < 1e-9
    assert sol.primal_residual < 1e-9


def test_zero_rows_are_dropped():
    """The ADAM shape: a weld with two identically zero rows."""
    rng = np.random.default_rng(3)
    H, g, A, b = _problem(rng, 14, 6)
    A[[3, 4]] = 0.0
    b[[3, 4]] = 0.0
    kkt = KKTSystem(H, g, A, b)
    sol = KKTSolver().solve(kkt)
    assert sol.rank == 4
    keep = [0, 1, 2, 5]
    reduced = KKTSystem(H, g, A[keep], b[keep])
    ref = np.linalg.solve(reduced.matrix(), reduced.rhs())
    np.testing.assert_allclose(sol.x, ref[:14], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[:14])))
    np.testing.assert_allclose(sol.multiplier[keep], ref[14:], rtol=1e-8)
    np.testing.assert_array_equal(sol.multiplier[[3, 4]], 0.0)


def test_zero_rows_and_dependent_rows():
    """Zero rows and, among the others, a dependent one: the eigen fallback."""
    rng = np.random.default_rng(4)
    n = 12
    H, g, A, b = _problem(rng, n, 6)
    A[2] = 0.0
    b[2] = 0.0
    A[5] = 2.0 * A[0] - A[1]
    b[5] = 2.0 * b[0] - b[1]
    kkt = KKTSystem(H, g, A, b)
    sol = KKTSolver().solve(kkt)
    assert sol.rank == 4
    ref = np.linalg.lstsq(kkt.matrix(), kkt.rhs(), rcond=1e-12)[0]
    np.testing.assert_allclose(sol.x, ref[:n], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[:n])))
    np.testing.assert_allclose(
        sol.multiplier, ref[n:], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[n:]))
    )
    assert sol.inconsistency < 1e-9


def test_inconsistent_rhs_is_reported():
    """b outside the range of A: solved on the range, the rest is reported."""
    n, m, rank = 12, 6, 4
    rng = np.random.default_rng(9)
    H, g, A, b = _problem(rng, n, m, rank)
    U, _, _ = np.linalg.svd(A)
    outside = U[:, rank:] @ np.array([3e-4, -4e-4])  # norm 5e-4
    kkt = KKTSystem(H, g, A, b + outside)
    sol = KKTSolver().solve(kkt)
    assert sol.rank == rank
    np.testing.assert_allclose(sol.inconsistency, 5e-4, rtol=1e-6)
    # The solution is that of the consistent part of b.
    ref = np.linalg.lstsq(KKTSystem(H, g, A, b).matrix(), np.concatenate([-g, b]), rcond=1e-12)[0]
    np.testing.assert_allclose(sol.x, ref[:n], rtol=1e-8, atol=1e-8 * np.max(np.abs(ref[:n])))
    np.testing.assert_allclose(sol.primal_residual, np.max(np.abs(outside)), rtol=1e-6)
    # ProxSuite on the raw rows does not converge (why the rows are reduced).
    qp = proxsuite.proxqp.dense.QP(n, m, 0)
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 500
    qp.settings.verbose = False
    qp.init(H, g, A, b + outside, None, None, None)
    qp.solve()
    assert qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


def test_unconstrained_rows_all_zero():
    """A = 0 (rank 0): the unconstrained minimiser H x = -g."""
    rng = np.random.default_rng(12)
    H, g, A, _ = _problem(rng, 6, 3)
    sol = KKTSolver().solve(KKTSystem(H, g, np.zeros_like(A), np.zeros(3)))
    assert sol.rank == 0
    np.testing.assert_allclose(sol.x, np.linalg.solve(H, -g), rtol=1e-8)
    np.testing.assert_array_equal(sol.multiplier, 0.0)


def _bad_systems():
    rng = np.random.default_rng(0)
    H, g, A, b = _problem(rng, 5, 2)
    nan_H = H.copy()
    nan_H[1, 1] = np.nan
    inf_b = b.copy()
    inf_b[0] = np.inf
    return {
        "H not square": (H[:, :4], g, A, b),
        "g too long": (H, np.zeros(6), A, b),
        "g a matrix": (H, g[:, None], A, b),
        "A wrong columns": (H, g, A[:, :4], b),
        "A a vector": (H, g, A[0], b[:1]),
        "b wrong length": (H, g, A, np.zeros(3)),
        "NaN in H": (nan_H, g, A, b),
        "inf in b": (H, g, A, inf_b),
    }


@pytest.mark.parametrize("name", list(_bad_systems()))
@pytest.mark.parametrize("solver", [KKTSolver, SchurKKTSolver])
def test_bad_shapes_raise(name, solver):
    kkt = KKTSystem(*_bad_systems()[name])
    with pytest.raises(InvalidInputError) as info:
        solver().solve(kkt)
    assert isinstance(info.value, FlexarmError)


# ------------------------------------------------------- the direct solve
def _rounding(K, z, rhs) -> float:
    """Rounding of a residual K z - rhs and of a dense solve, N = size of z (_check_kkt)."""
    return z.size * 100 * EPS * (np.linalg.norm(K, 2) * np.linalg.norm(z) + np.linalg.norm(rhs))


@pytest.mark.parametrize("n, m", [(6, 1), (12, 5), (20, 6), (30, 12)])
def test_the_direct_solve_is_exact_to_rounding(n, m):
    """SchurKKTSolver's residual is at rounding level (no solver tolerance) and its
    solution within _check_kkt's bound of the dense LU solve."""
    rng = np.random.default_rng(n * 10 + m)
    kkt = KKTSystem(*_problem(rng, n, m))
    sol = SchurKKTSolver().solve(kkt)
    K, rhs = kkt.matrix(), kkt.rhs()
    z = np.concatenate([sol.x, sol.multiplier])
    assert np.linalg.norm(K @ z - rhs) <= _rounding(K, z, rhs)
    _check_kkt(sol, kkt)
    assert sol.iterations == 0 and sol.rank == m


@pytest.mark.parametrize(
    "case", ["zero rows", "dependent rows", "zero and dependent rows", "no rows", "rank 0"]
)
def test_the_direct_solve_reduces_the_rows_as_kktsolver(case):
    """The same rank-revealing reduction (reduce_rows) as KKTSolver: rank, the rows kept,
    the minimum-norm multiplier; the two solutions agree within KKTSolver's residual."""
    rng = np.random.default_rng(21)
    n = 12
    H, g, A, b = _problem(rng, n, 6)
    if "zero" in case:
        A[[1, 4]], b[[1, 4]] = 0.0, 0.0
    if "dependent" in case:
        A[5], b[5] = 2.0 * A[0] - A[2], 2.0 * b[0] - b[2]
    if case == "no rows":
        A, b = A[:0], b[:0]
    if case == "rank 0":
        A, b = np.zeros_like(A), np.zeros_like(b)
    kkt = KKTSystem(H, g, A, b)
    direct, prox = SchurKKTSolver().solve(kkt), KKTSolver().solve(kkt)
    red = reduce_rows(A, b, 1e-7)
    assert direct.rank == prox.rank == red.rank
    if red.rows is not None:
        np.testing.assert_array_equal(direct.multiplier[~red.rows], 0.0)
    # Both against the reduced, nonsingular system (the rows solved with).
    reduced = KKTSystem(H, g, red.A, red.b)
    K, rhs = reduced.matrix(), reduced.rhs()
    ref = np.linalg.solve(K, rhs)
    Kinv = np.linalg.norm(np.linalg.inv(K), 2)
    for sol in (direct, prox):
        y = sol.multiplier if red.basis is None else red.basis.T @ sol.multiplier
        if red.rows is not None:
            y = sol.multiplier[red.rows]
        z = np.concatenate([sol.x, y])
        bound = Kinv * (np.linalg.norm(K @ z - rhs) + _rounding(K, z, rhs))
        assert np.max(np.abs(z - ref)) <= bound
    assert direct.primal_residual <= _rounding(K, ref, rhs)
    assert direct.inconsistency <= _rounding(K, ref, rhs)


def test_the_direct_solve_refuses_an_indefinite_matrix():
    rng = np.random.default_rng(5)
    H, g, A, b = _problem(rng, 6, 2)
    H[0, 0] = -1.0
    with pytest.raises(SolverError, match="not positive definite"):
        SchurKKTSolver().solve(KKTSystem(H, g, A, b))
