"""Solve a calibration problem: what the data can see, the fit, and how well it is known.

:func:`solve` works in three steps on a problem: a
:class:`~flexarm.identify.problem.Problem` (measured modes) or any object with
its ``free`` parameters (:class:`~flexarm.identify.parameters.FreeParameter`),
their ``nominal`` values and ``scales``, and ``residuals(values)`` (weighted,
in units of their expected errors; :mod:`flexarm.control.config.fit_run` fits a
measured run this way):

1. **Identifiability.** The Jacobian :math:`J` of the weighted residuals in the
   scaled unknowns (central differences at the nominal values) is decomposed,
   :math:`J = U\\Sigma V^T`. A direction :math:`v_k` with
   :math:`\\sigma_k <` :data:`IDENTIFIABLE` moves the residuals by less than that
   many expected errors for a 100 % change of the parameters: the data cannot see
   it. The parameter loading most on such directions is left at its nominal
   value (not fitted to noise) and the decomposition repeated, until every
   direction left is seen; each unseen combination is reported
   (``0.71 link3.GJ + 0.70 link5.GJ``).
2. **The fit.** Bounded nonlinear least squares (:func:`scipy.optimize.least_squares`,
   trust-region reflective, the parameters' physical bounds) from the nominal values.
3. **How well.** At the optimum, :math:`\\mathrm{cov}(x) = s^2 (J^TJ)^{-1}` with
   :math:`s^2 = \\max(1, \\|r\\|^2/(m - n))` (the residuals are in units of their
   expected errors: a fit worse than expected widens the errors, a better one
   does not narrow them below the assumed noise), standard errors and
   correlations in the parameters' units.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.optimize

__all__ = ["IDENTIFIABLE", "Identifiability", "Solution", "identifiability", "solve"]

#: Smallest singular value of a seen direction [expected errors per unit relative change].
IDENTIFIABLE = 2.0
#: Central-difference step of the identifiability Jacobian (relative to each scale) [-].
FD_STEP = 1e-5


class Identifiability(NamedTuple):
    """What the data can see, at the nominal values.

    Attributes:
        singular_values: Of the full Jacobian, decreasing ``(n,)`` [-].
        directions: Their right singular vectors, one per row ``(n, n)``.
        fitted: Which parameters are fitted ``(n,)`` bool (the others stay nominal).
        unseen: The combinations the data cannot separate, as text.
    """

    singular_values: np.ndarray
    directions: np.ndarray
    fitted: np.ndarray
    unseen: tuple[str, ...]


class Solution(NamedTuple):
    """A solved calibration.

    Attributes:
        values: The identified parameters [their units] ``(n,)``.
        std_errors: Their standard errors (0 for those left nominal) ``(n,)``.
        correlation: Their correlation matrix ``(n, n)`` (identity rows for nominal ones).
        identifiability: What the data could see.
        residuals: The weighted residuals at the optimum ``(m,)`` [-].
        nominal_residuals: The same at the nominal values.
        evaluations: How many times the model was evaluated.
        converged: Whether the least-squares solver met its tolerance.
    """

    values: np.ndarray
    std_errors: np.ndarray
    correlation: np.ndarray
    identifiability: Identifiability
    residuals: np.ndarray
    nominal_residuals: np.ndarray
    evaluations: int
    converged: bool


def identifiability(problem, threshold: float = IDENTIFIABLE) -> Identifiability:
    """Step 1 of :func:`solve` (module docstring)."""
    scales, nominal = problem.scales, problem.nominal
    J = _jacobian(problem, nominal, np.ones(len(nominal), dtype=bool), scales)
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    names = [p.name for p in problem.free]
    unseen = tuple(_combination(v, names) for s, v in zip(sv, Vt, strict=True) if s < threshold)
    fitted = np.ones(len(names), dtype=bool)
    while fitted.any():
        _, s, V = np.linalg.svd(J[:, fitted], full_matrices=False)
        weak = s < threshold
        if not weak.any():
            break
        load = np.zeros(len(names))
        load[fitted] = np.sum(V[weak] ** 2, axis=0)
        fitted[int(np.argmax(load))] = False
    return Identifiability(sv, Vt, fitted, unseen)


def solve(problem, threshold: float = IDENTIFIABLE) -> Solution:
    """Identify the free parameters of ``problem`` (module docstring).

    The solver's unknowns are :math:`u_j = 1 + \\ln(p_j/s_j)` for a stiffness (a
    frequency goes as its square root: nearly linear in the logarithm, and a
    stiffness stays positive) and :math:`u_j = p_j/s_j` for a damping ratio or a
    payload's mass (which may be 0): :math:`u_j = 1 + p_j/s_j`.
    """
    free = problem.free
    scales, nominal = problem.scales, problem.nominal
    ident = identifiability(problem, threshold)
    fit = ident.fitted
    log = np.array([p.lower > 0 for p in free])
    lower = _to_u(np.array([p.lower for p in free]), scales, log)
    upper = _to_u(np.array([p.upper for p in free]), scales, log)
    u0 = _to_u(nominal, scales, log)
    count = [0]

    def residuals(u_fit):
        count[0] += 1
        u = u0.copy()
        u[fit] = u_fit
        return problem.residuals(_from_u(u, scales, log))

    def jacobian(u_fit):
        """Central differences with the absolute step :data:`FD_STEP` in ``u`` (SciPy's
        relative step shrinks to nothing at a payload of 0 kg)."""
        cols = []
        for k in range(u_fit.size):
            up, down = u_fit.copy(), u_fit.copy()
            up[k] += FD_STEP
            down[k] = max(down[k] - FD_STEP, lower[fit][k])
            cols.append((residuals(up) - residuals(down)) / (up[k] - down[k]))
        return np.column_stack(cols)

    r0 = problem.residuals(nominal)
    values, std, corr = nominal.copy(), np.zeros(len(free)), np.eye(len(free))
    r, converged = r0, True
    if fit.any():
        start = np.clip(u0[fit], lower[fit], upper[fit])
        res = scipy.optimize.least_squares(
            residuals, start, jac=jacobian, bounds=(lower[fit], upper[fit]), method="trf",
            x_scale=1.0, xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=100,
        )  # fmt: skip
        u = u0.copy()
        u[fit] = res.x
        values = _from_u(u, scales, log)
        r, converged = res.fun, bool(res.status > 0)
        J = _jacobian(problem, values, fit, scales)  # unscaled by the bounds, unlike res.jac
        std[fit], corr_fit = _errors(J, r, scales[fit])
        corr[np.ix_(fit, fit)] = corr_fit
    evaluations = count[0] + 4 * len(free) + 1  # and identifiability's and the errors' Jacobians
    return Solution(values, std, corr, ident, r, r0, evaluations, converged)


def _to_u(p: np.ndarray, scales: np.ndarray, log: np.ndarray) -> np.ndarray:
    """The solver's unknowns of parameters ``p`` (see :func:`solve`), offset by 1.

    The offset keeps the nominal point away from 0, where the trust-region
    solver's first radius (the norm of the start) would be nothing.
    """
    x = p / scales
    return 1.0 + np.where(log, np.log(np.where(log, x, 1.0)), x)


def _from_u(u: np.ndarray, scales: np.ndarray, log: np.ndarray) -> np.ndarray:
    """The parameters [their units] of the solver's unknowns ``u``."""
    v = u - 1.0
    return np.where(log, np.exp(np.where(log, v, 0.0)), v) * scales


def _jacobian(problem, values, which, scales) -> np.ndarray:
    """Central differences of the weighted residuals in the scaled parameters ``which``."""
    cols = []
    for j in np.flatnonzero(which):
        h = FD_STEP * scales[j]
        up, down = values.copy(), values.copy()
        up[j] += h
        down[j] -= h
        if down[j] < problem.free[j].lower:  # one-sided at a bound (a payload of 0 kg)
            down[j] = values[j]
            cols.append((problem.residuals(up) - problem.residuals(down)) / FD_STEP)
            continue
        cols.append((problem.residuals(up) - problem.residuals(down)) / (2 * FD_STEP))
    return np.column_stack(cols)


def _errors(J: np.ndarray, r: np.ndarray, scales: np.ndarray):
    """Standard errors [the parameters' units] and correlations of the fitted parameters."""
    m, n = J.shape
    s2 = max(1.0, float(r @ r) / (m - n)) if m > n else 1.0
    cov = s2 * np.linalg.pinv(J.T @ J)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    scale = np.where(sd > 0, sd, 1.0)
    return sd * scales, cov / np.outer(scale, scale)


def _combination(v: np.ndarray, names) -> str:
    """``"0.71 link3.GJ + 0.70 link5.GJ"``: a direction's entries of 5 % and more."""
    v = v if v[np.argmax(np.abs(v))] > 0 else -v
    big = [(c, n) for c, n in zip(v, names, strict=True) if abs(c) >= 0.05]
    return " ".join(f"{'+' if c >= 0 else '-'} {abs(c):.2f} {n}" for c, n in big).lstrip("+ ")
