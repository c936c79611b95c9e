"""A certificate for the Python path's row tests: their answer, without them, near where they ran.

:meth:`flexarm.python_step.DirectStep.kept_rows` runs two tests on the grasp rows
:math:`A = J_{b1} - J_{b2}` each step (which rows are numerically zero, and whether
the rest are independent: :func:`flexarm.kkt.reduce_rows`'s). Along a trajectory
:math:`A` moves little from step to step, and the answer changes only where a
singular value crosses the tests' tolerance. :class:`RowCertificate` bounds how far
:math:`A` may move from where the tests last ran with their answer unchanged
(Weyl's inequality and the rounding of the tests), so that one subtraction and one
dot product answer the step instead of a Gram matrix, its pattern and LAPACK's
pivoted Cholesky. The answer is the tests' own: the step is bit for bit the same.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ALL_ROWS", "RowCertificate"]

#: Every row kept (the rows' index where no row is dropped).
ALL_ROWS = slice(None)
_EPS = float(np.finfo(float).eps)


class RowCertificate:
    """A certificate that the rows' tests give one answer for any ``A`` near ``A_0``.

    At ``A_0`` (``m`` rows, ``n`` columns) the tests kept the ``r`` rows :math:`K`
    (independent) and dropped the rows :math:`Z`. Weyl's inequality bounds the smallest singular value of the kept rows
    of :math:`A = A_0 + \\Delta` by :math:`\\sigma_{\\min}(A_K) \\ge
    \\sigma_{\\min}(A_{0K}) - \\|\\Delta_K\\|_F`, and every row norm and every pivot of
    a Cholesky of :math:`G = A_K A_K^T` is at least :math:`\\sigma_{\\min}(A_K)^2`.
    So with :math:`\\|\\Delta_K\\|_F < \\rho = s/2`, :math:`s` the smallest singular
    value of :math:`A_{0K}` less the SVD's error bound, every kept row's
    :math:`G_{ii}` exceeds the tests' ``tol2`` and ``dpstrf`` finds them independent
    whenever

    .. math::

        \\rho^2 > 2\\,\\mathrm{tol}^2 \\max(1, a^2) + 100\\,(n + r^2)\\,\\varepsilon\\, a^2,
        \\qquad a = \\|A_0\\|_F + \\rho + \\sqrt{m}\\,\\rho_Z,

    the first term the largest ``tol2`` can be, the second a generous bound on the
    rounding of :math:`G` and of the pivoted Cholesky (Higham, *Accuracy and
    Stability of Numerical Algorithms*, ch. 10). A dropped row stays dropped while
    its norm is below ``tol`` (``tol2`` is at least ``tol**2``): with
    :math:`\\|\\Delta_i\\| < \\rho_Z = \\mathrm{tol}(1 - 10^{-6}) - \\max_{i \\in Z}
    \\|A_{0i}\\|`. One test covers both: :math:`\\sum_i w_i^2 \\|\\Delta_i\\|^2 < 1`
    with :math:`w_i = 1/\\rho` on the kept rows and :math:`1/\\rho_Z` on the dropped
    ones, less the rounding of that sum. The answer is then the tests' own, exactly:
    the step is bit for bit the same with or without the certificate.
    """

    __slots__ = ("A", "S_c", "S_f", "limit", "rows", "weight")

    def __init__(self, A, weight, limit, rows, S_c, S_f):
        self.A, self.weight, self.limit = A, weight, limit
        self.rows, self.S_c, self.S_f = rows, S_c, S_f

    @classmethod
    def of(cls, A, kept, rank_tol2: float):
        """The certificate about ``A`` for the tests' answer ``kept`` (``(rows, S_c,
        S_f, r)`` of :func:`flexarm.python_step._kept_rows`), or ``None`` where no radius is safe.

        ``weight`` is :math:`w_i` on each entry of :math:`\\Delta` (flat), ``None``
        where every row is kept (then ``limit`` is :math:`\\rho^2`, else 1), less the
        rounding of the computed sum, at most ~:math:`(nr + 4)\\varepsilon` of it.
        """
        rows, (m, n) = kept[0], A.shape
        A_K = A if rows is ALL_ROWS else A.take(rows, 0)
        r = A_K.shape[0]
        if not r:
            return None
        s_min = float(np.linalg.svd(A_K, compute_uv=False)[-1])
        norm = float(np.linalg.norm(A))
        rho = 0.5 * (s_min - 64.0 * n * _EPS * norm)  # less LAPACK's SVD error, generously
        dropped = np.ones(m, bool)
        dropped[rows] = False
        tol = rank_tol2**0.5
        a_z = float(np.sqrt(np.max(np.sum(A[dropped] ** 2, 1), initial=0.0)))
        rho_z = tol * (1.0 - 1e-6) - a_z if dropped.any() else np.inf
        a2 = (norm + rho + m**0.5 * (rho_z if dropped.any() else 0.0)) ** 2
        bound = 2.0 * rank_tol2 * max(1.0, a2) + 100.0 * (n + r * r) * _EPS * a2
        if not (rho > 0.0 and rho * rho > bound and rho_z > 0.0):
            return None
        slack = 1.0 - 1e-10
        if not dropped.any():
            return cls(A.copy(), None, rho * rho * slack, rows, kept[1], kept[2])
        weight = np.repeat(np.where(dropped, 1.0 / rho_z, 1.0 / rho), n)
        return cls(A.copy(), weight, slack, rows, kept[1], kept[2])

    def kept(self, A):
        """The tests' answer for ``A`` (covered): ``(rows, A_r, S_c, S_f)`` as
        :meth:`flexarm.python_step.DirectStep._rows_of` gives it."""
        rows = self.rows
        return rows, (A if rows is ALL_ROWS else A.take(rows, 0)), self.S_c, self.S_f

    def covers(self, A) -> bool:
        """Whether ``A`` (the selected rows) is within the radius (NaN is not)."""
        D = (A - self.A).ravel()
        if self.weight is not None:
            D = D * self.weight
        return bool(D.dot(D) < self.limit)
