"""Build, then solve: equality-constrained KKT systems with ProxSuite.

A :class:`KKTSystem` is the quadratic programme

.. math::

    \\min_x \\tfrac12 x^T H x + g^T x \\quad\\text{s.t.}\\quad A x = b,
    \\qquad
    \\begin{bmatrix} H & A^T \\\\ A & 0 \\end{bmatrix}
    \\begin{bmatrix} x \\\\ \\lambda \\end{bmatrix} =
    \\begin{bmatrix} -g \\\\ b \\end{bmatrix}

(ProxSuite's sign convention for the multiplier :math:`\\lambda`). For forward
dynamics :math:`H = M`, :math:`g = -(L\\tau - h - Kq - g)`, :math:`A` the grasp
constraint and :math:`\\lambda = f_r` (eqs. 20-22).

**Rank-deficient constraints.** :math:`A` may have dependent rows (a planar arm
with prismatic deflections cannot rotate its hand about in-plane axes, so a 6D
weld has zero rows). Once the loop drifts, :math:`b` leaves the range of
:math:`A` and ProxSuite reports the equality system infeasible.
:class:`KKTSolver` therefore reduces the rows first: numerically zero rows are
dropped (their multiplier is 0), the remaining rows are checked with a pivoted
(rank-revealing) Cholesky factorisation of :math:`A A^T`, and if they are still
dependent the rows are replaced by the range basis of the eigendecomposition
:math:`A A^T = U \\Sigma^2 U^T`: :math:`A_r = U_r^T A`, :math:`b_r = U_r^T b`,
with the minimum-norm multiplier :math:`\\lambda = U_r \\lambda_r`. The part of :math:`b` outside the
range of :math:`A` is reported in ``KKTSolution.inconsistency``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from ._proxsuite import proxsuite
from .exceptions import InvalidInputError, SolverError

_dsyevd = scipy.linalg.lapack.dsyevd
_dpstrf = scipy.linalg.lapack.dpstrf
_dposv = scipy.linalg.lapack.dposv
_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED

__all__ = [
    "WHITEN_CONDITION",
    "KKTSolution",
    "KKTSolver",
    "KKTSystem",
    "SchurKKTSolver",
    "reduce_rows",
]

#: Condition number of ``H`` above which :class:`KKTSolver` whitens by default.
WHITEN_CONDITION = 1e5


class KKTSystem(NamedTuple):
    """An equality-constrained QP (see the module docstring).

    Attributes:
        H: Hessian ``(n, n)``, symmetric positive definite.
        g: Linear term ``(n,)``.
        A: Constraint matrix ``(m, n)``.
        b: Constraint right-hand side ``(m,)``.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray

    def matrix(self) -> np.ndarray:
        """The full KKT matrix :math:`[[H, A^T], [A, 0]]`."""
        m = self.A.shape[0]
        return np.block([[self.H, self.A.T], [self.A, np.zeros((m, m))]])

    def rhs(self) -> np.ndarray:
        """The KKT right-hand side :math:`[-g; b]`."""
        return np.concatenate([-self.g, self.b])


class KKTSolution(NamedTuple):
    """Solution of a :class:`KKTSystem`.

    Attributes:
        x: Primal solution ``(n,)``.
        multiplier: Minimum-norm multiplier :math:`\\lambda` ``(m,)``.
        rank: Numerical rank of ``A``.
        primal_residual: :math:`\\|A x - b\\|_\\infty` over all rows.
        dual_residual: :math:`\\|H x + g + A^T\\lambda\\|_\\infty`.
        inconsistency: Norm of the part of ``b`` outside the range of ``A``.
        iterations: ProxSuite iterations.
    """

    x: np.ndarray
    multiplier: np.ndarray
    rank: int
    primal_residual: float
    dual_residual: float
    inconsistency: float
    iterations: int


class KKTSolver:
    """Solves :class:`KKTSystem` with ProxSuite's dense backend, warm-started.

    Args:
        eps_abs: ProxSuite absolute tolerance (its default 1e-3 is far too
            loose for dynamics; flexarm uses 1e-10).
        rank_tol: Singular values of ``A`` below ``rank_tol * max(1, sigma_max)``
            count as zero.
        max_iter: ProxSuite iteration limit.
        residuals: Fill the residual fields of :class:`KKTSolution` (a few
            microseconds per solve; the integrators turn them off and get NaN).
        whiten: Solve in whitened coordinates :math:`y = L^T x` (:math:`H = LL^T`),
            so that ProxSuite sees :math:`H = I`. ``None`` (default) decides on
            the first solve of each size: whiten when the condition number of
            :math:`H` exceeds :data:`WHITEN_CONDITION`. The segmented ``precise``
            link model needs it (its relative twists have inertias near
            1e-7 kg m^2 beside arms of kilograms, and ProxSuite then stops with
            DUAL_INFEASIBLE or at a residual far from the solution); the other
            models never reach the threshold and are solved exactly as before.
    """

    def __init__(
        self,
        eps_abs: float = 1e-10,
        rank_tol: float = 1e-7,
        max_iter: int = 1000,
        residuals: bool = True,
        whiten: bool | None = None,
    ):
        self.residuals = bool(residuals)
        self.whiten = whiten
        self._whiten_by_size: dict[int, bool] = {}
        self.eps_abs = float(eps_abs)
        self.rank_tol = float(rank_tol)
        self.max_iter = int(max_iter)
        self._qps: dict[tuple[int, int], proxsuite.proxqp.dense.QP] = {}

    def _qp(self, n: int, m: int):
        qp = self._qps.get((n, m))
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(n, m, 0)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.max_iter
            qp.settings.verbose = False
            qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
            self._qps[(n, m)] = qp
            return qp, True
        return qp, False

    def solve(self, kkt: KKTSystem, check: bool = True) -> KKTSolution:
        """Solve one KKT system.

        Args:
            kkt: The system.
            check: Validate shapes and finiteness (inner loops that built the
                system themselves pass ``False``).

        Raises:
            InvalidInputError: inconsistent shapes or non-finite entries.
            SolverError: ProxSuite did not reach the tolerance.
        """
        H, g, A, b = kkt
        n = H.shape[0]
        if check:
            self._check(H, g, A, b)
        red = self._reduce_rows(A, b)
        whiten = self._whiten_by_size.get(n) if self.whiten is None else self.whiten
        if whiten is None:
            w = np.linalg.eigvalsh(H)
            whiten = bool(w[0] <= 0.0 or w[-1] > WHITEN_CONDITION * w[0])
            self._whiten_by_size[n] = whiten
        Hq, gq, Aq, Lc = H, g, red.A, None
        if whiten:
            try:
                Lc = np.linalg.cholesky(H)
            except np.linalg.LinAlgError as exc:
                raise SolverError("H is not positive definite (Cholesky failed)") from exc
            Hq = np.eye(n)
            gq = scipy.linalg.solve_triangular(Lc, g, lower=True)
            Aq = scipy.linalg.solve_triangular(Lc, red.A.T, lower=True).T if red.rank else red.A
        qp, fresh = self._qp(n, red.rank)
        if fresh:
            qp.init(Hq, gq, Aq, red.b, None, None, None)
        else:
            qp.update(Hq, gq, Aq, red.b, None, None, None, update_preconditioner=False)
        qp.solve()
        res = qp.results
        if res.info.status != _SOLVED:
            raise SolverError(
                f"ProxSuite returned {res.info.status} after {res.info.iter} iterations"
            )
        x = res.x.copy()
        if whiten:
            x = scipy.linalg.solve_triangular(Lc.T, x, lower=False)
        lam = red.multiplier(res.y, A.shape[0])
        if not self.residuals:
            nan = float("nan")
            return KKTSolution(x, lam, red.rank, nan, nan, nan, int(res.info.iter))
        primal = float(np.max(np.abs(A @ x - b))) if A.shape[0] else 0.0
        dual = float(np.max(np.abs(H @ x + g + A.T @ lam)))
        inconsistency = red.inconsistency(b)
        return KKTSolution(x, lam, red.rank, primal, dual, inconsistency, int(res.info.iter))

    def _reduce_rows(self, A: np.ndarray, b: np.ndarray) -> _ReducedRows:
        """Rank-revealing reduction of the constraint rows (:func:`reduce_rows`)."""
        return reduce_rows(A, b, self.rank_tol)

    @staticmethod
    def _check(H, g, A, b) -> None:
        n = H.shape[0] if H.ndim == 2 else -1
        if H.shape != (n, n) or g.shape != (n,) or A.ndim != 2 or A.shape[1] != n:
            raise InvalidInputError(
                "kkt", (H.shape, g.shape, A.shape, b.shape), "H (n,n), g (n,), A (m,n), b (m,)"
            )
        if b.shape != (A.shape[0],):
            raise InvalidInputError("kkt.b", b.shape, f"shape ({A.shape[0]},)")
        if not (
            np.isfinite(H).all()
            and np.isfinite(g).all()
            and np.isfinite(A).all()
            and np.isfinite(b).all()
        ):
            raise InvalidInputError("kkt", "non-finite entries", "finite H, g, A, b")


def reduce_rows(A: np.ndarray, b: np.ndarray, rank_tol: float) -> _ReducedRows:
    """Rank-revealing reduction of the constraint rows (:class:`_ReducedRows`).

    Drop (numerically) zero rows (squared norm at most
    ``rank_tol**2 * max(1, largest squared row norm)``), check the rest with a
    pivoted Cholesky of :math:`AA^T` (LAPACK ``dpstrf``), and only if that finds a
    dependency fall back to the eigendecomposition of :math:`AA^T` (``dsyevd``; the
    rows on its range). :class:`KKTSolver` and :class:`SchurKKTSolver` share it, as
    the kernel's ``RowReduction`` (``kernel/src/kkt.cpp``) does the same.
    """
    m = A.shape[0]
    if not m:
        return _ReducedRows(A, b, 0, None, None)
    rn = np.einsum("ij,ij->i", A, A)
    tol2 = rank_tol**2 * max(1.0, float(rn.max()))
    nz = rn > tol2
    rows, Ar, br = None, A, b
    if not nz.all():
        rows, Ar, br = nz, A[nz], b[nz]
    r = Ar.shape[0]
    if r > 1:
        _, _, rank, _ = _dpstrf(Ar @ Ar.T, tol=tol2)
        if rank < r:
            s2, Uf, _ = _dsyevd(A @ A.T)
            Ur = Uf[:, s2 > tol2]
            return _ReducedRows(Ur.T @ A, Ur.T @ b, Ur.shape[1], None, Ur)
    return _ReducedRows(Ar, br, r, rows, None)


class SchurKKTSolver:
    """Solves :class:`KKTSystem` directly: Cholesky of ``H``, Schur complement of the rows.

    The rows are reduced as :class:`KKTSolver` reduces them (:func:`reduce_rows`);
    then with the Cholesky factorisation of :math:`H`, :math:`x_0 = -H^{-1}g` and
    :math:`Y = H^{-1}A_r^T` (one LAPACK ``dposv`` on ``1 + r`` columns), the
    :math:`r \\times r` Schur complement :math:`S = A_r Y` (``dposv`` again) gives

    .. math::

        S\\,\\lambda_r = A_r x_0 - b_r, \\qquad x = x_0 - Y\\lambda_r,

    and :math:`\\lambda` the minimum-norm multiplier of all rows. Exact to
    rounding, no iterations and no tolerance: the Python twin of the compiled
    step's solve (``kernel/src/schur.cpp``, which factorises ``H`` on the
    kinematic tree instead). ``H`` must be positive definite.

    Args:
        rank_tol: As :class:`KKTSolver`.
        residuals: Fill the residual fields of :class:`KKTSolution` (else NaN).
    """

    def __init__(self, rank_tol: float = 1e-7, residuals: bool = True):
        self.rank_tol = float(rank_tol)
        self.residuals = bool(residuals)

    def solve(self, kkt: KKTSystem, check: bool = True) -> KKTSolution:
        """Solve one KKT system (``iterations`` is 0).

        Raises:
            InvalidInputError: inconsistent shapes or non-finite entries (``check``).
            SolverError: ``H`` or the Schur complement is not positive definite.
        """
        H, g, A, b = kkt
        if check:
            KKTSolver._check(H, g, A, b)
        red = reduce_rows(A, b, self.rank_tol)
        R = np.empty((H.shape[0], 1 + red.rank), order="F")
        R[:, 0] = -g
        R[:, 1:] = red.A.T
        _, Y, info = _dposv(H, R, lower=False)
        if info != 0:
            raise SolverError("the step matrix H is not positive definite (Cholesky failed)")
        x, y = Y[:, 0], _EMPTY
        if red.rank:
            Yc = Y[:, 1:]
            _, y, info = _dposv(red.A @ Yc, red.A @ x - red.b, lower=False)
            if info != 0:
                raise SolverError("the constraint rows' Schur complement is not positive definite")
            x = x - Yc @ y
        lam = red.multiplier(y, A.shape[0])
        if not self.residuals:
            nan = float("nan")
            return KKTSolution(x, lam, red.rank, nan, nan, nan, 0)
        primal = float(np.max(np.abs(A @ x - b))) if A.shape[0] else 0.0
        dual = float(np.max(np.abs(H @ x + g + A.T @ lam)))
        return KKTSolution(x, lam, red.rank, primal, dual, red.inconsistency(b), 0)


class _ReducedRows(NamedTuple):
    """The constraint rows a KKT solve keeps (:func:`reduce_rows`).

    Attributes:
        A: The kept rows (or their combinations on the range of :math:`AA^T`).
        b: Their right-hand side.
        rank: How many.
        rows: Mask of the rows kept when zero rows were dropped (else ``None``).
        basis: :math:`U_r`, the eigen-basis of a rank-deficient :math:`AA^T` (else ``None``).
    """

    A: np.ndarray
    b: np.ndarray
    rank: int
    rows: np.ndarray | None
    basis: np.ndarray | None

    def multiplier(self, y: np.ndarray, m: int) -> np.ndarray:
        """The multiplier of all ``m`` original rows from the solver's ``y``."""
        if self.basis is not None:
            return self.basis @ y
        if self.rows is not None:
            lam = np.zeros(m)
            lam[self.rows] = y
            return lam
        return y.copy()

    def inconsistency(self, b: np.ndarray) -> float:
        """The part of ``b`` no multiplier can balance (dropped or off the range of the rows)."""
        if self.basis is not None:
            return float(np.linalg.norm(b - self.basis @ self.b))
        if self.rows is not None:
            dropped = b[~self.rows]
            return math.sqrt(float(dropped @ dropped))
        return 0.0
