"""The Python path's direct step in few, large calls, its constant parts made once.

:class:`DirectStep` is what :meth:`flexarm.integrator.SemiImplicitEuler.step`
runs with its default (direct) solver. It solves the step's KKT system of
:meth:`~flexarm.integrator.SemiImplicitEuler.step_system` (the reference, solved
there by :class:`~flexarm.kkt.SchurKKTSolver`) divided by :math:`\\Delta t`,

.. math::

    \\begin{bmatrix} H/\\Delta t & A_r^T \\\\ A_r & 0 \\end{bmatrix}
    \\begin{bmatrix} \\Delta v \\\\ \\mu_r/\\Delta t \\end{bmatrix} =
    \\begin{bmatrix} u - D v - (E/\\Delta t) v - (h + g) \\\\ b_r \\end{bmatrix},
    \\qquad \\frac{H}{\\Delta t} = \\frac{M}{\\Delta t} + D + \\frac{E}{\\Delta t},

with :math:`u = L\\tau + L\\Lambda\\dot\\theta_c - K(e - e_0)` (plus the URDF
friction's linearisation), :math:`D` the implicit diagonal, :math:`E` the
constant share (coupled damping, implicit springs) and
:math:`b = -\\beta c(q)/\\Delta t - A v` (eqs. 17-18 at the velocity level).
One call of Pinocchio's ``forwardDynamics`` (the variant that reads ``M`` and
``h + g`` of the state's ``computeAllTerms`` pass) solves it on the kinematic
tree: the sparse :math:`UDU^T` factorisation of :math:`H/\\Delta t` written over
the state's mass matrix, then the rows' Schur complement. Its multiplier is
:math:`-\\mu_r/\\Delta t = -f_r`. Exact to rounding, as the reference.

The rows are those :func:`~flexarm.kkt.reduce_rows` keeps, decided by its two
tests each step from one Gram matrix (:meth:`DirectStep.kept_rows`); when they
are dependent (a singular configuration) or :math:`E` couples coordinates that
are not on one branch of the tree, :meth:`DirectStep.solve` returns ``None``
and the integrator solves the reference system instead.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack

__all__ = ["DirectStep"]

_dpstrf = scipy.linalg.lapack.dpstrf
#: Every row kept.
_ALL = slice(None)


class DirectStep:
    """The direct step of one :class:`~flexarm.integrator.SemiImplicitEuler` (module docstring).

    Args:
        system: The cooperative system.
        dt: Step [s].
        beta: Loop-closure gain [-].
        d_struct: Diagonal structural damping ``(nv,)`` [N s/m] (zero on the joints).
        H_extra: The constant share :math:`E` of the step matrix ``(nv, nv)`` or ``None``.
        rank_tol: As :class:`~flexarm.kkt.SchurKKTSolver`.
    """

    def __init__(self, system, dt: float, beta: float, d_struct, H_extra, rank_tol: float = 1e-7):
        fm = system.fmodel
        self.dt = dt
        self._inv_dt = 1.0 / dt
        self._c_gain = beta / dt
        self._rank_tol2 = rank_tol**2
        self._th = fm.theta_idx_v
        self._e_q, self._e_rest = fm.e_idx_q, fm.e_rest
        self._jd = fm.joint_dynamics
        self._E_dt = None if H_extra is None else H_extra / dt
        self.on_tree = H_extra is None or _on_branches(system.model, H_extra)
        self._rows = system.constrained_idx
        self._kept = {}  # pattern of G_ii > tol2 -> (index of the kept rows, their f_r rows)
        self._linear = _LinearForce(fm, system.nv, d_struct, self._E_dt)
        self._gain_key = self._linear_map = None

    def solve(self, state, tau, servo_gain, velocity_command):
        """:math:`v^+` [rad/s, m/s], the impulse :math:`\\mu` of the constrained rows
        [N s, N m s] and :math:`f_r` (6,) [N, N m] of one step from ``state`` (inputs unchecked).

        ``None`` when the reference system must be solved instead (module
        docstring); then ``state`` is untouched. Otherwise the state's Pinocchio
        data holds the step's factorisation (its mass matrix is overwritten), so
        the caller updates ``state`` next.
        """
        kept = self.kept_rows(state) if self.on_tree else None
        if kept is None:
            return None
        _, f_rows, A = kept
        v = state.v
        tau_tree, d = self._generalized_force(state, tau, servo_gain, velocity_command)
        c = state.closure_error()
        if f_rows is not _ALL:
            c = c[f_rows]
        gamma = self._c_gain * c + A @ v  # -b_r
        H_dt, H_dt_diag = state.tree_matrix()  # the state's M, overwritten by H / dt
        H_dt *= self._inv_dt
        H_dt_diag += d
        if self._E_dt is not None:
            H_dt += self._E_dt
        dv = pin.forwardDynamics(state.model, state.data, tau_tree, A, gamma, 0.0)
        f_r = np.zeros(6)
        f_r[f_rows] = -state.data.lambda_c
        return v + dv, (f_r if self._rows.size == 6 else f_r[self._rows]) * self.dt, f_r

    def _generalized_force(self, state, tau, servo_gain, velocity_command):
        """:math:`u - Dv - (E/\\Delta t)v` [N m, N] and the implicit diagonal ``D``.

        The linear part is one product with the map of :class:`_LinearForce`,
        made again only when the servo gains change.
        """
        key = None if servo_gain is None else servo_gain.tobytes()
        if key != self._gain_key or self._linear_map is None:
            self._linear_map = self._linear.at(servo_gain)
            self._gain_key = key
        W, d, W_cmd = self._linear_map
        x = state.q[self._e_q] - self._e_rest
        if servo_gain is not None and velocity_command is not None:
            tau_tree = W @ np.concatenate((x, state.v, velocity_command))
        else:
            tau_tree = W_cmd @ np.concatenate((x, state.v))
        th = self._th
        if tau is not None:
            tau_tree[th] += tau
        if self._jd is not None:  # URDF joint friction, linearised about v (implicit)
            v_th = state.v[th]
            lin = self._jd.linearization(v_th)
            d = d.copy()
            d[th] += lin.slope
            tau_tree[th] += lin.torque
        return tau_tree, d

    def kept_rows(self, state):
        """The grasp rows :func:`~flexarm.kkt.reduce_rows` keeps at ``state``, by its tests.

        Its two tests from one Gram matrix :math:`G = AA^T` of all rows: rows
        whose squared norm :math:`G_{ii}` is at most ``tol2`` are dropped, and the
        pivoted Cholesky of :math:`G` (LAPACK ``dpstrf``, the same tolerance)
        gives the rank. A dropped row cannot be a pivot while a kept row's
        remaining pivot exceeds ``tol2``, so this is the rank of the kept rows
        as :func:`~flexarm.kkt.reduce_rows` finds it on them.

        Returns:
            ``(rows, f_rows, A_r)``: the kept rows of the constrained ones (a
            slice of all or an index), their directions among the six of
            :math:`f_r` and :math:`c` (likewise) and the rows themselves;
            ``None`` if they are dependent.
        """
        J = state.J_object
        A = J[0] - J[1]
        if self._rows.size != 6:
            A = A.take(self._rows, axis=0)
        G = np.dot(A, A.T)
        rn = G.diagonal().tolist()
        tol2 = self._rank_tol2 * max(1.0, max(rn))
        pattern = tuple([x > tol2 for x in rn])
        kept = self._kept.get(pattern)
        if kept is None:
            kept = self._kept[pattern] = _kept_rows(pattern, self._rows)
        rows, f_rows, r = kept
        if r > 1:
            _, _, rank, _ = _dpstrf(G.T, tol=tol2, overwrite_a=True)  # G.T: G, in Fortran order
            if rank < r:
                return None
        return rows, f_rows, (A if rows is _ALL else A.take(rows, axis=0))


class _LinearForce:
    """The step's generalised force that is linear in the state, as one matrix.

    .. math::

        u - Dv - \\frac{E}{\\Delta t} v = W \\begin{bmatrix} e - e_0 \\\\ v \\\\
        \\dot\\theta_c \\end{bmatrix}, \\qquad
        W = \\begin{bmatrix} -L_e K_{ee} & -D - E/\\Delta t & L\\Lambda \\end{bmatrix}

    (the joint torque :math:`\\tau` and the friction are added to it), and
    the diagonal :math:`D` (structural damping, servo gains).
    """

    def __init__(self, fm, nv: int, d_struct: np.ndarray, E_dt):
        self._nv, self._th = nv, fm.theta_idx_v
        K = np.zeros((nv, fm.n_e))
        K[fm.e_idx_v] = -fm.K_ee
        self._K = K
        self._d_struct = d_struct
        self._E_dt = E_dt

    def at(self, servo_gain):
        """``(W, D, W without its command columns)`` for these gains (``None``: none)."""
        th, nv = self._th, self._nv
        d = self._d_struct.copy()
        L_gain = np.zeros((nv, th.size))
        if servo_gain is not None:
            d[th] = servo_gain
            L_gain[th, np.arange(th.size)] = servo_gain
        Wv = -np.diag(d) if self._E_dt is None else -np.diag(d) - self._E_dt
        W = np.hstack((self._K, Wv, L_gain))
        W_cmd = np.ascontiguousarray(W[:, : -th.size])
        return W, d, W_cmd


def _kept_rows(pattern: tuple[bool, ...], directions: np.ndarray):
    """``(rows, f_rows, count)`` for a pattern of kept rows (:meth:`DirectStep.kept_rows`)."""
    if all(pattern):
        return _ALL, (_ALL if directions.size == 6 else directions), len(pattern)
    rows = np.flatnonzero(pattern)
    rows.flags.writeable = False
    f_rows = directions[rows]
    f_rows.flags.writeable = False
    return rows, f_rows, rows.size


def _on_branches(model: pin.Model, E: np.ndarray) -> bool:
    """Whether every off-diagonal entry of ``E`` joins a coordinate to one of its
    ancestors (the sparsity Pinocchio's tree factorisation of the mass matrix keeps)."""
    parent = list(model.createData().parents_fromRow)
    for i, j in zip(*np.nonzero(np.triu(E, 1)), strict=True):
        k = int(j)
        while k > i:
            k = parent[k]
        if k != i:
            return False
    return True
