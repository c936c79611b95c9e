"""The re-timing look-ahead's joint rates: the law's inverse of :math:`J_{D\\theta}` without an SVD.

:class:`~flexarm.control.laws.retiming.PlanRetimer` needs, at each of a dozen
predicted configurations, the joint rates :math:`J^{+}(q_i) S \\dot z` of a
planned *position* rate :math:`\\dot z = [\\dot p; 0]`, and whether :math:`q_i`
is singular for the law's inverse. The law's own
:meth:`~flexarm.control.laws.hybrid.SymmetricHybridController.pinv` takes a
thin SVD of :math:`J` (most of the look-ahead's cost); :class:`PositionLookahead`
gives the same rates from a Cholesky factorisation, for the inverses that have
a closed form through the Gram matrix:

* **the rotation is left out.** Eq. (30) rotates the relative rows by
  :math:`R_a^T`: :math:`J = P J_0`, :math:`P = \\mathrm{diag}(I_6, R_a^T, R_a^T)`
  orthogonal. For every inverse of the law (undamped, damped, truncated)
  :math:`(PJ_0)^{+} = J_0^{+} P^T`, and :math:`P^T \\dot z = \\dot z` when only
  the first three entries are non-zero; the singular values are :math:`J_0`'s.
  So the object frames' rotations (``updateFramePlacement``, :math:`R_a`) are
  never formed.
* **the inverse through the Gram matrix.** With :math:`J` of full rank
  :math:`n = \\min(12, n_\\theta)` and damping :math:`\\lambda \\ge 0`,

  .. math::

      J^{+}b = J^T (JJ^T + \\lambda^2 I)^{-1} b \\;(12 \\le n_\\theta), \\qquad
      J^{+}b = (J^TJ + \\lambda^2 I)^{-1} J^T b \\;(12 > n_\\theta),

  equal to the SVD's :math:`V \\Sigma(\\Sigma^2 + \\lambda^2)^{-1} U^T b`, solved
  with LAPACK's ``potrf``/``potrs`` on the :math:`n \\times n` Gram matrix :math:`G`.
* **the singularity test without eigenvalues.** The law refuses
  :math:`\\sigma_n / \\sigma_1 <` ``singular_threshold`` :math:`t` (undamped), i.e.
  :math:`\\rho = \\lambda_{min}(G)/\\lambda_{max}(G) < t^2`. From the Cholesky factor
  :math:`G = LL^T`: :math:`\\|G^{-1}\\|_2 = \\|L^{-1}\\|_2^2 \\le F = \\|L^{-1}\\|_F^2
  \\le n\\|G^{-1}\\|_2` and :math:`\\lambda_{max} \\le \\operatorname{tr} G \\le n
  \\lambda_{max}`, so :math:`\\rho \\in [1/(F\\operatorname{tr}G),\\; n^2/(F
  \\operatorname{tr}G)]`: the bounds decide, and only where they straddle
  :math:`t^2` are the eigenvalues computed (``eigvalsh``). The decision is the
  SVD's, but for a ratio within rounding of the threshold.

A law whose inverse is not the stock one (a subclass's ``pinv``), or an undamped
law of lower rank than :math:`J`'s size (truncated SVD), keeps the SVD path
(:meth:`LawInverse.of` returns ``None``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.cooperative import CooperativeSystem

__all__ = ["LawInverse", "PositionLookahead"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class LawInverse(NamedTuple):
    """What the look-ahead needs of the law's inverse of :math:`J_{D\\theta}`.

    Attributes:
        rank: The law's rank of :math:`J` [-].
        damping: Damped least-squares factor :math:`\\lambda` [-].
        singular_threshold: Relative singular-value threshold :math:`t` [-].
    """

    rank: int
    damping: float
    singular_threshold: float

    @classmethod
    def of(cls, pinv, size: int) -> LawInverse | None:
        """The inverse of ``pinv`` (a law's bound ``pinv``) if it has the Gram form, else None.

        Args:
            pinv: The law's ``pinv(J, svd)``.
            size: :math:`\\min(12, n_\\theta)` [-].
        """
        law = getattr(pinv, "__self__", None)
        if getattr(pinv, "__func__", None) is not SymmetricHybridController.pinv:
            return None
        inverse = cls(int(law.rank), float(law.damping), float(law.singular_threshold))
        return inverse if inverse.damping > 0 or inverse.rank == size else None


class PositionLookahead:
    """:math:`J^{+}(q) S [\\dot p; 0]` at any configuration (module docstring), with its own data.

    Args:
        system: The cooperative system.
        selection: Diagonal of :math:`S` ``(12,)``.
    """

    def __init__(self, system: CooperativeSystem, selection):
        self.model = system.model
        self._data = system.model.createData()
        self._frames = [arm.object_frame for arm in system.arms]
        self._theta = system.fmodel.theta_idx_v
        self._selection = np.asarray(selection, dtype=float)[:3].copy()
        n_theta = len(self._theta)
        self.size = min(12, n_theta)
        self._wide = n_theta >= 12
        self._jacobian = np.empty((12, n_theta))

    def jacobian(self, q) -> np.ndarray:
        """:math:`J_0(q)`: eq. (30) without the rotation of the relative rows ``(12, n_theta)``."""
        model, data, J = self.model, self._data, self._jacobian
        pin.computeJointJacobians(model, data, q)  # forward kinematics included
        J1, J2 = (pin.getFrameJacobian(model, data, f, _LWA)[:, self._theta] for f in self._frames)
        np.multiply(0.5, J1 + J2, out=J[:6])
        np.subtract(J1, J2, out=J[6:])
        return J

    def joint_rate(self, q, position_rate, inverse: LawInverse) -> np.ndarray | None:
        """The joint rates [rad/s] of the planned position rate [m/s]; None where ``q`` is singular.

        Args:
            q: Configuration.
            position_rate: :math:`\\dot p` ``(3,)`` [m/s].
            inverse: The law's inverse (:meth:`LawInverse.of`).
        """
        J = self.jacobian(q)
        b = np.zeros(12)
        b[:3] = self._selection * position_rate
        G = J @ J.T if self._wide else J.T @ J
        if inverse.damping > 0:
            G[np.diag_indices_from(G)] += inverse.damping**2
        L, info = lapack.dpotrf(G, lower=1, clean=1)
        if info != 0 or (inverse.damping == 0 and _singular(G, L, inverse.singular_threshold)):
            return None
        y, info = lapack.dpotrs(L, b if self._wide else J.T @ b, lower=1)
        if info != 0:
            return None
        return J.T @ y if self._wide else y


def _singular(G: np.ndarray, L: np.ndarray, threshold: float) -> bool:
    """:math:`\\sqrt{\\lambda_{min}/\\lambda_{max}}(G) <` ``threshold``, from the bounds of the docstring."""
    L_inv, info = lapack.dtrtri(L, lower=1)
    if info != 0:
        return True
    flat = L_inv.ravel()
    bound = 1.0 / (float(flat @ flat) * float(G.trace()))
    t2, n = threshold * threshold, G.shape[0]
    if bound >= t2:
        return False
    if n * n * bound < t2:
        return True
    eig = np.linalg.eigvalsh(G)
    return bool(np.sqrt(max(eig[0], 0.0) / eig[-1]) < threshold)
