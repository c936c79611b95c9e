"""The symmetric hybrid law compiled in the kernel: its constants, NumPy's BLAS, its run.

:meth:`CompiledHybridLaw.run` runs control samples of the scenario's loop with the
plain symmetric hybrid law (paper eqs. 27-29, ``law="paper"`` or ``"integral"``)
inside :class:`~flexarm.kernel.StepKernel`, one C++ call for all of them: per
sample the control period with the command held, the sample written into the
record (:meth:`StepKernel.record`'s work), then the law,

.. math::

    \\dot\\theta_c = J_{D\\theta}^{+} S K_{zp} e_z
    + \\Lambda^{-1} J_{D\\theta}^T (I - S)[K_{hp} e_h + K_i \\xi], \\qquad
    \\xi \\leftarrow \\xi + T_s (I - S)(h_d - h).

``flexarm.control`` decides when a run may take it (a law without terms on the
kernel's rigid plant, :mod:`flexarm.control.scenario.compiled_law`); this module
only knows arrays.

**Bit for bit the Python law.** The C++ (``kernel/src/hybrid_law.cpp``) does each
elementwise operation of ``SymmetricHybridController.update_measured`` in its
order and hands each product NumPy hands to BLAS to the very routines NumPy's
``matmul`` calls (``cblas_dgemm``/``cblas_dgemv`` of NumPy's own BLAS, by address,
with the arguments NumPy passes for these layouts): BLAS kernels sum in their own
order (FMA, blocking), which no hand-written loop reproduces. :func:`numpy_blas`
finds those routines among the process's loaded libraries and checks them against
NumPy on products of the law's shapes; without them (another BLAS, another
platform) :func:`compiled_hybrid_law` returns ``None`` and the Python law runs.
``FLEXARM_COMPILED_LAW=0`` (:data:`LAW_ENV`) turns the compiled law off.

**One exception, by default: the inverse.** Where the law is undamped and
:math:`J_{D\theta}` has full column rank (``rank == n_theta <= 12``: the ADAM pair,
the UR5 pair), the compiled law solves :math:`J_{D\theta}^{+} S K_{zp} e_z` as the
least-squares problem it is, by Householder QR (a quarter of the SVD's cost, ~6 %
of the section-6 run), wherever :math:`\\|R\\|_F \\|R^{-1}\\|_F` certifies that the
SVD route's singular test could not fire; elsewhere, and with
``FLEXARM_LAW_INVERSE=svd`` (:data:`INVERSE_ENV`), it forms the SVD's pseudo-inverse
with the Python law's arithmetic, bit for bit. The two inverses are the same
least-squares solution to rounding; the runs they give differ to rounding
(``tests/test_compiled_law.py`` measures how far).
"""

from __future__ import annotations

import ctypes
import functools
import os
from typing import NamedTuple

import numpy as np

from .exceptions import InvalidInputError, SolverError
from .kernel_path import _ext

__all__ = [
    "INVERSES",
    "INVERSE_ENV",
    "LAW_ENV",
    "CompiledHybridLaw",
    "HeldState",
    "NumpyBlas",
    "TermConstants",
    "compiled_hybrid_law",
    "law_enabled",
    "law_inverse",
    "no_terms",
]

#: Environment variable: ``0``, ``off``, ``false`` or ``python`` run the Python law.
LAW_ENV = "FLEXARM_COMPILED_LAW"
#: Environment variable: the compiled law's inverse of J_Dtheta, one of :data:`INVERSES`.
INVERSE_ENV = "FLEXARM_LAW_INVERSE"
#: ``qr`` (default): least squares by Householder QR where certified regular;
#: ``svd``: the SVD's pseudo-inverse always (the Python law's arithmetic).
INVERSES = ("qr", "svd")

# The CBLAS symbols of NumPy's BLAS builds: (gemm, gemv, 64-bit integers).
_SYMBOLS = (
    ("scipy_cblas_dgemm64_", "scipy_cblas_dgemv64_", True),  # NumPy >= 2 wheels
    ("cblas_dgemm64_", "cblas_dgemv64_", True),
)


class NumpyBlas(NamedTuple):
    """NumPy's ``cblas_dgemm`` and ``cblas_dgemv`` by address.

    Attributes:
        gemm: Address of ``cblas_dgemm``.
        gemv: Address of ``cblas_dgemv``.
        ilp64: Whether its integers are 64-bit.
        library: The shared library they are in.
    """

    gemm: int
    gemv: int
    ilp64: bool
    library: str


def law_inverse() -> str:
    """:data:`INVERSE_ENV`'s inverse (default ``"qr"``), checked against :data:`INVERSES`."""
    name = os.environ.get(INVERSE_ENV, "").strip().lower() or "qr"
    if name not in INVERSES:
        raise InvalidInputError(INVERSE_ENV, name, f"one of {INVERSES}")
    return name


def law_enabled() -> bool:
    """Whether :data:`LAW_ENV` allows the compiled law (default: yes)."""
    return os.environ.get(LAW_ENV, "").strip().lower() not in ("0", "off", "false", "python")


@functools.cache
def numpy_blas(n_theta: int) -> NumpyBlas | None:
    """NumPy's BLAS routines, checked bit for bit against NumPy on the law's shapes.

    Args:
        n_theta: Number of actuated joints (the law's products are ``(n_theta, 12)``).

    Returns:
        The routines, or ``None`` when none are found or they round otherwise than NumPy.
    """
    for library in _loaded_blas_libraries():
        try:
            lib = ctypes.CDLL(library)
        except OSError:
            continue
        for gemm_name, gemv_name, ilp64 in _SYMBOLS:
            gemm, gemv = getattr(lib, gemm_name, None), getattr(lib, gemv_name, None)
            if gemm is None or gemv is None:
                continue
            blas = NumpyBlas(_address(gemm), _address(gemv), ilp64, library)
            if _rounds_as_numpy(gemm, gemv, ilp64, n_theta):
                return blas
    return None


def _loaded_blas_libraries() -> list[str]:
    """Shared libraries of this process whose name says BLAS (Linux: ``/proc/self/maps``)."""
    try:
        with open("/proc/self/maps") as f:
            paths = [line.split(maxsplit=5)[-1].strip() for line in f if "blas" in line.lower()]
    except OSError:
        return []
    found = dict.fromkeys(p for p in paths if p.startswith("/"))
    here = os.path.dirname(os.path.dirname(np.__file__))  # NumPy's own (numpy.libs) first
    return sorted(found, key=lambda p: not (p.startswith(here) and "numpy" in p))


def _address(fn) -> int:
    return int(ctypes.cast(fn, ctypes.c_void_p).value)


def _rounds_as_numpy(gemm, gemv, ilp64: bool, n_theta: int) -> bool:
    """Whether the routines, called as the kernel calls them, give NumPy's products bit for bit."""
    i = ctypes.c_int64 if ilp64 else ctypes.c_int
    dp, d = ctypes.POINTER(ctypes.c_double), ctypes.c_double
    gemm.restype = gemv.restype = None
    gemm.argtypes = [ctypes.c_int] * 3 + [i] * 3 + [d, dp, i, dp, i, d, dp, i]
    gemv.argtypes = [ctypes.c_int] * 2 + [i] * 2 + [d, dp, i, dp, i, d, dp, i]

    def ptr(a):
        return a.ctypes.data_as(dp)

    rng = np.random.default_rng(20260)
    r = min(12, n_theta)
    for m, k, n in ((3, 3, 3), (n_theta, r, 12)):  # the orientation error's and J^+'s products
        for _ in range(8):
            A, B = rng.standard_normal((m, k)), rng.standard_normal((k, n))
            C = np.zeros((m, n))
            gemm(101, 111, 111, m, n, k, 1.0, ptr(A), k, ptr(B), n, 0.0, ptr(C), n)
            if not np.array_equal(C, A @ B):
                return False
    for _ in range(8):  # J^+ @ rate and J.T @ force: A (12, n) column-major
        A, x = np.asfortranarray(rng.standard_normal((12, n_theta))), rng.standard_normal(12)
        y = np.zeros(n_theta)
        gemv(102, 112, 12, n_theta, 1.0, ptr(A.T), 12, ptr(x), 1, 0.0, ptr(y), 1)
        if not np.array_equal(y, A.T @ x):
            return False
    return True


class TermConstants(NamedTuple):
    """The built-in terms of a compiled hybrid law, as arrays (``flexarm.control`` forms them).

    Attributes:
        kinematics: The law's own model for gravity compensation and the posture task
            (:func:`flexarm.kernel_qp_law.model_setup`'s dict), or ``None`` without either.
        gravity: Whether the gravity compensation :math:`g_\\theta(q)` is a sample torque.
        posture: The posture task's arrays (the compiled QP law's ``posture`` dict), or
            ``None`` without one.
        task_rates: The task-rate terms in the law's list order, each ``"velocity"``
            (:math:`S\\dot z_d`) or ``"integral"`` (:math:`K_{zi}\\zeta`).
        selection: :math:`S` ``(12,)`` [-] (velocity feed-forward).
        integral: ``(gain, step, max)``: :math:`S K_{zi}` [1/s], :math:`T_s S` [s] and the
            anti-windup bound [m s, rad s], each ``(12,)`` (zeros without the integral).
        friction: ``(c, F_c, v_b)`` of the friction feed-forward, each ``(n_theta,)``
            [N m s/rad, N m, rad/s], or ``None``.
    """

    kinematics: dict | None
    gravity: bool
    posture: dict | None
    task_rates: tuple
    selection: np.ndarray
    integral: tuple
    friction: tuple | None


def no_terms() -> TermConstants:
    """The constants of a law without terms."""
    z = np.zeros(12)
    return TermConstants(None, False, None, (), z, (z, z, z), None)


class HeldState(NamedTuple):
    """What a compiled run carries from sample to sample, in and out of :meth:`CompiledHybridLaw.run`.

    Attributes:
        command: The command held into the next sample ``(n_theta,)`` [rad/s].
        xi: The force integral :math:`\\xi` ``(12,)`` [N s, N m s].
        zeta: The position integral :math:`\\zeta` ``(12,)`` [m s, rad s].
        feedforward: The feed-forward torque held into the next sample [N m] or ``None``.
        period_torque: The torque held over the next period [N m] or ``None``.
    """

    command: np.ndarray
    xi: np.ndarray
    zeta: np.ndarray
    feedforward: np.ndarray | None
    period_torque: np.ndarray | None


class CompiledHybridLaw:
    """The symmetric hybrid law's constants and its built-in terms in the kernel (module docstring).

    Made by :func:`compiled_hybrid_law`; the arrays are the Python law's own.
    """

    def __init__(self, handle, terms, n_theta: int):
        self._handle = handle
        self._terms = terms
        self.n_theta = n_theta
        self._none = np.zeros(0)

    def run(self, kernel, rec, samples, desired, held: HeldState, records) -> tuple:
        """Control samples ``samples = (begin, end, first_steps, n_sub)`` on ``kernel``.

        Args:
            kernel: The run's :class:`~flexarm.kernel.StepKernel`.
            rec: Its :class:`~flexarm.kernel.SampleRecord` (row ``k``: sample ``k``).
            samples: ``(begin, end, first_steps, n_sub)``: samples ``begin .. end - 1``,
                ``first_steps`` physics steps before sample 0, ``n_sub`` before the others.
            desired: ``(z_d, z_dot_d, h_d)``: :math:`z_d` and :math:`\\dot z_d` ``(rows, 12)``
                C-ordered [m, rad; m/s, rad/s] and :math:`h_d` ``(12,)`` [N, N m].
            held: The state held into sample ``begin``.
            records: ``(commands, torques)``, each ``(rows, n_theta)`` C-ordered: row ``k``
                written with sample ``k``'s command [rad/s] and feed-forward torque [N m].

        Returns:
            ``(held, singular)``: the state after the last sample run, and the sample whose
            :math:`J_{D\\theta}` was singular (its sample recorded, no command computed; the
            run stops there) or ``-1``.

        Raises:
            SolverError: ProxSuite did not reach its tolerance.
        """
        z_d, z_dot, h_d = desired
        commands, torques = records
        none = self._none
        ff = none if held.feedforward is None else held.feedforward
        tau = none if held.period_torque is None else held.period_torque
        try:
            out = kernel._k.run_hybrid(
                rec.handle, self._handle, self._terms, tuple(samples), z_d, z_dot, h_d,
                commands, torques, held.command, held.xi, held.zeta, ff, tau,
            )  # fmt: skip
        except _ext.KernelSolverError as exc:
            raise SolverError(str(exc)) from None
        except (_ext.KernelInputError, TypeError) as exc:
            raise InvalidInputError("run_hybrid", tuple(samples), str(exc)) from None
        command, xi, zeta, ff, tau, singular = out
        after = HeldState(command, xi, zeta, ff if ff.size else None, tau if tau.size else None)
        return after, singular


def compiled_hybrid_law(
    gains,
    servo_gain,
    integral: bool,
    rank: int,
    damping_sq: float,
    singular_threshold: float,
    terms: TermConstants | None = None,
) -> CompiledHybridLaw | None:
    """The law in the kernel, or ``None`` (no kernel, :data:`LAW_ENV` off, no NumPy BLAS).

    Args:
        gains: ``(rate_gain, force_gain, xi_gain, integral_gain)``, each ``(12,)``:
            :math:`S K_{zp}` [1/s], :math:`(I - S) K_{hp}` [-], :math:`T_s (I - S)` on the
            controllable directions [s], :math:`(I - S) K_i` [1/s].
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        integral: The ``"integral"`` law (else ``"paper"``).
        rank: The rank of :math:`J_{D\\theta}` its pseudo-inverse keeps.
        damping_sq: :math:`\\lambda^2` of the damped least-squares inverse, as the Python law
            forms it (``damping**2``; 0: none) [-].
        singular_threshold: Relative singular-value threshold.
        terms: The law's built-in terms (``None``: none).
    """
    servo_gain = np.asarray(servo_gain, dtype=float)
    n_theta = servo_gain.size
    if _ext is None or not law_enabled():
        return None
    blas = numpy_blas(n_theta)
    if blas is None:
        return None
    handle = _ext.HybridLaw(
        *(np.asarray(g, dtype=float) for g in gains),
        servo_gain,
        bool(integral),
        int(rank),
        float(damping_sq),
        float(singular_threshold),
        blas.gemm,
        blas.gemv,
        blas.ilp64,
    )
    handle.least_squares = law_inverse() == "qr"
    return CompiledHybridLaw(handle, _terms_handle(terms or no_terms(), n_theta), n_theta)


def _terms_handle(terms: TermConstants, n_theta: int):
    """The kernel's ``HybridTerms`` of ``terms``."""
    friction = terms.friction
    c, f, band = (
        (np.zeros(0),) * 3 if friction is None else (np.asarray(x, float) for x in friction)
    )
    gain, step, bound = (np.asarray(x, dtype=float) for x in terms.integral)
    return _ext.HybridTerms(
        terms.kinematics, bool(terms.gravity), terms.posture, list(terms.task_rates),
        np.asarray(terms.selection, dtype=float), gain, step, bound,
        friction is not None, c, f, band,
    )  # fmt: skip
