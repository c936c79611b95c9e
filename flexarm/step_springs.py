"""The springs in a fixed step: their highest frequency, explicit or implicit, the step matrix's share.

:func:`spring_treatment` decides whether a semi-implicit step treats the springs
implicitly (:math:`\\Delta t^2 K` in the step matrix) and refuses an explicit
step beyond its stability limit (:func:`check_step`);
:func:`implicit_spring_terms` gives the springs' and the structural damping's
share of the step matrix. Shared by :class:`flexarm.integrator.SemiImplicitEuler`,
:class:`flexarm.integrator.RK4`, :class:`flexarm.kernel.StepKernel` and the
compliant grasp's integrator (:mod:`flexarm.contact.integrator`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .cooperative import CooperativeSystem
from .exceptions import InvalidInputError
from .system_cache import dynamics_key, system_memo

__all__ = [
    "STABILITY_LIMIT",
    "check_step",
    "highest_spring_frequency",
    "implicit_spring_terms",
    "spring_treatment",
]

#: Explicit stability limits :math:`\\omega_{max}\\Delta t` of the two schemes
#: (symplectic Euler: 2; classical RK4 on the imaginary axis: :math:`2\\sqrt2`).
STABILITY_LIMIT = {"semi-implicit": 2.0, "rk4": 2.0 * np.sqrt(2.0)}


def highest_spring_frequency(system: CooperativeSystem, q=None) -> float:
    """Highest natural frequency of the springs with the joints free [rad/s].

    The generalised eigenvalues of :math:`K_{ee}` against the deflections'
    Schur complement of the mass matrix,
    :math:`M_{ee} - M_{e\\theta}M_{\\theta\\theta}^{-1}M_{\\theta e}` (the
    inertia a deflection sees when the joints move freely; the grasp
    constraint can only lower the top frequency), at ``q`` (default ``q0``); computed
    once per system and ``q`` (:func:`flexarm.system_cache.system_memo`).
    """
    fm = system.fmodel
    if fm.n_e == 0:
        return 0.0
    q = system.q0 if q is None else fm.check_q(q)
    key = ("highest_spring_frequency", q.tobytes(), *dynamics_key(system))
    return system_memo(system, key, lambda: _highest_frequency(system, q))


def _highest_frequency(system: CooperativeSystem, q) -> float:
    """:func:`highest_spring_frequency` at ``q`` (checked) [rad/s]."""
    fm = system.fmodel
    model = system.model
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    e, th = fm.e_idx_v, fm.theta_idx_v
    M_ee = M[np.ix_(e, e)]
    if th.size:
        M_ee = M_ee - M[np.ix_(e, th)] @ np.linalg.solve(M[np.ix_(th, th)], M[np.ix_(th, e)])
    import scipy.linalg

    w2 = scipy.linalg.eigh(fm.K_ee, 0.5 * (M_ee + M_ee.T), eigvals_only=True)
    return float(np.sqrt(max(w2[-1], 0.0)))


def check_step(system, dt: float, method: str, omega_max: float) -> None:
    """Refuse an explicit step ``dt`` [s] beyond ``method``'s limit for ``omega_max`` [rad/s].

    Raises:
        InvalidInputError: ``dt`` above :math:`\\lambda/\\omega_{max}` (field ``dt``),
            :math:`\\lambda` the scheme's limit (:data:`STABILITY_LIMIT`).
    """
    limit = STABILITY_LIMIT[method]
    if omega_max * dt > limit:
        raise InvalidInputError(
            "dt",
            dt,
            f"at most {limit / omega_max:.3g} s, the largest stable step of {method} for "
            f"the stiffest spring mode ({omega_max / (2 * np.pi):.4g} Hz)",
            "use a smaller step" + (", or implicit_springs=True" if method != "rk4" else ""),
        )


def spring_treatment(
    system, dt: float, implicit_springs: bool | None, omega_max: float | None = None
) -> tuple[bool, float]:
    """Whether a semi-implicit step of ``dt`` [s] treats the springs implicitly, and ``omega_max``.

    ``None`` follows the model: implicit when :math:`\\omega_{max}\\Delta t > 1`
    (half the explicit limit; the paper model's steps stay explicit, a
    ``beam2`` link with torsion at 1 ms does not). ``False`` with a step
    beyond the explicit limit :math:`2/\\omega_{max}` is refused, naming it.
    Shared by :class:`SemiImplicitEuler` and :class:`flexarm.kernel.StepKernel`;
    ``omega_max`` [rad/s], when given, is :func:`highest_spring_frequency` already
    computed (the kernel of a run takes its integrator's).

    Raises:
        InvalidInputError: ``implicit_springs=False`` and ``dt`` above the limit (field ``dt``).
    """
    if omega_max is None:
        omega_max = highest_spring_frequency(system)
    if implicit_springs is None:
        return omega_max * dt > 1.0, omega_max
    if not implicit_springs:
        check_step(system, dt, "semi-implicit", omega_max)
    return bool(implicit_springs), omega_max


def implicit_spring_terms(fm, nv: int, dt: float, damping: bool, implicit_springs: bool):
    """The springs' and structural damping's share of a semi-implicit step matrix.

    Diagonal damping goes into the returned vector ``d`` (added as
    :math:`\\Delta t\\,d` to the diagonal each step, with the servo gains);
    coupled damping :math:`\\Delta t\\,C_{ee}` and implicit springs
    :math:`\\Delta t^2 K_{ee}` into a constant matrix (``None`` when zero).

    Args:
        fm: The springs (``e_idx_v``, ``c_e``, ``C_ee``, ``K_ee``, ``coupled``),
            e.g. a :class:`~flexarm.model.FlexibleModel`.
        nv: Size of the step's velocity vector.
        dt: Step [s].
        damping: Include structural damping.
        implicit_springs: Include :math:`\\Delta t^2 K_{ee}`.

    Returns:
        ``(d, extra)``: ``(nv,)`` [N s/m, N m s/rad] and ``(nv, nv)`` or ``None``.
    """
    d = np.zeros(nv)
    extra = np.zeros((nv, nv))
    e = np.ix_(fm.e_idx_v, fm.e_idx_v)
    if damping:
        if fm.coupled:
            extra[e] += dt * fm.C_ee
        else:
            d[fm.e_idx_v] = fm.c_e
    if implicit_springs:
        extra[e] += dt**2 * fm.K_ee
    return d, (extra if np.any(extra) else None)
