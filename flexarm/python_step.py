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
are not on one branch of the tree, :meth:`DirectStep.advance` stops before
that step and the integrator solves the reference system for it. Where the rows
moved less than :class:`~flexarm.row_certificate.RowCertificate`'s radius since the
tests last ran, their answer is taken without running them (the same answer, bit for
bit the same step).

:meth:`DirectStep.advance` takes a period's steps with the inputs held in one
loop (as the kernel's ``advance``): the force map made once, each quantity
read once a step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack

from .row_certificate import ALL_ROWS, RowCertificate
from .state import closure_of, step_pass

__all__ = ["Advanced", "DirectStep", "Kept"]

_dpstrf = scipy.linalg.lapack.dpstrf
#: Every row kept.
_ALL = ALL_ROWS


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
        self._e_q = fm.e_idx_q
        # x - 0.0 is x (signed zeros too): no subtraction where every rest deflection is zero
        self._e_rest = fm.e_rest if np.any(fm.e_rest) else None
        self._jd = fm.joint_dynamics
        self._E_dt = None if H_extra is None else H_extra / dt
        self.on_tree = H_extra is None or _on_branches(system.model, H_extra)
        self._rows = system.constrained_idx
        self._select = None if self._rows.size == 6 else self._rows
        self._kept = {}  # pattern of G_ii > tol2 -> _kept_rows(pattern)
        self._pattern = None  # the last tests' pattern
        self._sure = None  # a RowCertificate answer of the last tests
        self._answered = self._backoff = 0  # steps it answered; tested steps to wait
        self._linear = _LinearForce(fm, system.nv, d_struct, self._E_dt)
        self._gain_key = self._linear_map = None

    def advance(self, state, n: int, tau, servo_gain, velocity_command, integrate, track: bool):
        """Up to ``n`` steps of ``state`` in place with the inputs held (inputs unchecked).

        Each step: the rows' tests, the generalised force, the Baumgarte term from the
        closure error, one ``forwardDynamics``, :math:`v^+ = v + \\Delta v`, :math:`q^+`
        by ``integrate(q, v^+ \\Delta t)``, then :func:`~flexarm.state.step_pass` (the
        pass the next step reads) and :func:`~flexarm.state.closure_of`, the state's terms
        in locals, its last pass handed back once (:meth:`~flexarm.state.SystemState.set_stepped`).

        Args:
            state: The state, advanced in place.
            n: Steps to take.
            tau, servo_gain, velocity_command: As
                :meth:`~flexarm.integrator.SemiImplicitEuler.step`.
            integrate: :math:`q^+` of ``(q, dq)``; ``None``: ``q + dq``.
            track: Record the largest closure error after each step.

        Returns:
            :class:`Advanced`: fewer than ``n`` steps where the next one must solve the
            reference system (module docstring), ``state`` then at that step's start.
        """
        if not self.on_tree:
            return _NOTHING
        model, data, dt, inv_dt = state.model, state.data, self.dt, self._inv_dt
        th, e_q, e_rest, jd, E_dt = self._th, self._e_q, self._e_rest, self._jd, self._E_dt
        W, d, x_cmd = self._force_map(servo_gain, velocity_command)
        rows_of, forward, frames = self._rows_of, pin.forwardDynamics, state.object_frames
        H_dt, H_dt_diag = state.tree_matrix()  # views of the pass's M, overwritten by H / dt
        q, v, c = state.q, state.v, state.closure_error()
        (J1, J2), (T1, T2) = state.object_jacobians, state.transform_object_to_world
        S_f, closures = None, [] if track else None
        for k in range(n):
            kept = rows_of(J1 - J2)
            if kept is None:
                if k:
                    state.set_stepped(q, v, (J1, J2), (T1, T2), c)
                return self._advanced(k, data, S_f, closures)
            _, A, S_c, S_f = kept
            x = q.take(e_q) if e_rest is None else q.take(e_q) - e_rest
            tau_tree = W.dot(np.concatenate((x, v) if x_cmd is None else (x, v, x_cmd)))
            if tau is not None:
                tau_tree[th] += tau
            d_k = d if jd is None else self._friction(v, d, tau_tree)
            gamma = A.dot(v)  # -b_r = beta c_r / dt + A_r v
            gamma += S_c.dot(c)
            H_dt *= inv_dt
            H_dt_diag += d_k
            if E_dt is not None:
                H_dt += E_dt
            v = v + forward(model, data, tau_tree, A, gamma, 0.0)
            dq = v * dt
            q = q + dq if integrate is None else integrate(q, dq)
            J1, J2, T1, T2 = step_pass(model, data, q, v, frames)
            c = closure_of(T1, T2)
            if track:
                closures.append(c)
        if n:
            state.set_stepped(q, v, (J1, J2), (T1, T2), c)
        return self._advanced(n, data, S_f, closures)

    def _advanced(self, k: int, data, S_f, closures) -> Advanced:
        """:class:`Advanced` after ``k`` steps: the last one's multiplier is still the data's
        (the state's passes do not write it); the largest of the closure errors after
        each step, if tracked (one reduction a period; NaN carries through it)."""
        c_max = float(np.abs(closures).max()) if closures else 0.0
        if not k:
            return Advanced(0, None, None, c_max)
        f_r = S_f.dot(data.lambda_c)
        impulse = (f_r if self._select is None else f_r.take(self._select)) * self.dt
        return Advanced(k, f_r, impulse, c_max)

    def _force_map(self, servo_gain, velocity_command):
        """``(W, D, command)`` of :class:`_LinearForce` for these gains (made again only
        when they change), the command ``None`` where ``W`` has no command columns."""
        key = None if servo_gain is None else servo_gain.tobytes()
        if key != self._gain_key or self._linear_map is None:
            self._linear_map = self._linear.at(servo_gain)
            self._gain_key = key
        W, d, W_cmd = self._linear_map
        if servo_gain is not None and velocity_command is not None:
            return W, d, velocity_command
        return W_cmd, d, None

    def _friction(self, v, d, tau_tree):
        """The URDF joint friction linearised about ``v`` (implicit): its torque added to
        ``tau_tree`` in place, the implicit diagonal with its slope returned."""
        th = self._th
        lin = self._jd.linearization(v[th])
        d = d.copy()
        d[th] += lin.slope
        tau_tree[th] += lin.torque
        return d

    def kept_rows(self, A):
        """The grasp rows :func:`~flexarm.kkt.reduce_rows` keeps of :math:`A = J_{b1} - J_{b2}`.

        Its two tests from one Gram matrix :math:`G = AA^T` of the constrained
        rows: rows whose squared norm :math:`G_{ii}` is at most ``tol2`` are
        dropped, and the pivoted Cholesky of :math:`G` (LAPACK ``dpstrf``, the
        same tolerance) gives the rank. A dropped row cannot be a pivot while a
        kept row's remaining pivot exceeds ``tol2``, so this is the rank of the
        kept rows as :func:`~flexarm.kkt.reduce_rows` finds it on them.

        Args:
            A: All six rows ``(6, nv)`` [-, m].

        Returns:
            :class:`Kept`; ``None`` if the rows are dependent.
        """
        kept = self._rows_of(A)
        return None if kept is None else Kept(*kept)

    def _rows_of(self, A):
        """:meth:`kept_rows` as a plain tuple (the step's loop), ``None`` if dependent.

        Where :class:`RowCertificate` vouches for the last tests' answer at ``A``, that
        answer without running them; otherwise the tests, and a certificate of theirs.
        """
        if self._select is not None:
            A = A.take(self._select, 0)
        sure = self._sure
        if sure is not None and sure.covers(A):
            self._answered += 1
            return sure.kept(A)
        kept = self._tested(A)
        if kept is not None:
            self._certify(A)
        return kept

    def _certify(self, A) -> None:
        """A certificate of the tests' answer at ``A``, unless the last one did not last
        (answered fewer than 8 steps): then the next 64 tested steps make none (an SVD
        for a few steps' answers would cost more than the tests)."""
        if self._backoff:
            self._backoff -= 1
            return
        lasted = self._sure is None or self._answered >= 8
        self._sure = RowCertificate.of(A, self._kept[self._pattern], self._rank_tol2)
        self._answered = 0
        if not lasted or self._sure is None:
            self._backoff = 64

    def _tested(self, A):
        """The rows' two tests on ``A`` (the selected rows): the kept rows or ``None``."""
        G = A.dot(A.T)
        rn = G.diagonal().tolist()
        top = max(rn)
        tol2 = self._rank_tol2 * (top if top > 1.0 else 1.0)
        pattern = tuple([x > tol2 for x in rn])
        self._pattern = pattern
        kept = self._kept.get(pattern)
        if kept is None:
            kept = self._kept[pattern] = _kept_rows(pattern, self._rows, self._c_gain)
        rows, S_c, S_f, r = kept
        if r > 1 and _dpstrf(G.T, tol2, 0, 1)[2] < r:  # G.T: G, in Fortran order
            return None
        return rows, (A if rows is _ALL else A.take(rows, 0)), S_c, S_f


class Kept(NamedTuple):
    """The kept rows of one step (:meth:`DirectStep.kept_rows`).

    Attributes:
        rows: The kept rows of the constrained ones (a slice of all, or an index).
        A: The rows themselves ``(r, nv)`` [-, m].
        S_c: ``(r, 6)``: :math:`\\beta/\\Delta t` [1/s] times the kept directions of
            the closure error, the rows' Baumgarte term :math:`S_c c`.
        S_f: ``(6, r)``: :math:`f_r = S_f \\lambda_c` from Pinocchio's multiplier
            (:math:`-f_r` on the kept directions, zero elsewhere).
    """

    rows: object
    A: np.ndarray
    S_c: np.ndarray
    S_f: np.ndarray


class Advanced(NamedTuple):
    """What :meth:`DirectStep.advance` did.

    Attributes:
        steps: Steps taken.
        f_r: :math:`f_r` ``(6,)`` of the last one [N, N m] (``None`` if none).
        impulse: Its impulse :math:`\\mu` of the constrained rows [N s, N m s].
        closure_max: Largest :math:`|c(q)|` after each step, if tracked [m or rad].
    """

    steps: int
    f_r: np.ndarray | None
    impulse: np.ndarray | None
    closure_max: float


_NOTHING = Advanced(0, None, None, 0.0)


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


def _kept_rows(pattern: tuple[bool, ...], directions: np.ndarray, c_gain: float):
    """``(rows, S_c, S_f, count)`` for a pattern of kept rows (:meth:`DirectStep.kept_rows`).

    ``S_c`` has one entry a row, ``c_gain``: :math:`S_c c` is the same number as
    ``c_gain * c[f_rows]``; ``S_f`` puts minus Pinocchio's multiplier on the kept directions.
    """
    rows = _ALL if all(pattern) else np.flatnonzero(pattern)
    f_rows = directions if rows is _ALL else directions[rows]
    r = f_rows.size
    S_c = np.zeros((r, 6))
    S_c[np.arange(r), f_rows] = c_gain
    S_f = np.zeros((6, r))
    S_f[f_rows, np.arange(r)] = -1.0
    for a in (rows, S_c, S_f):
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
    return rows, S_c, S_f, r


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
