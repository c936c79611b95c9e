"""Why a run failed, named by the input that caused it: a gain outside the stable range, a target.

A run whose physics cannot go on ends in a solver's words ("ProxSuite did not
solve the step's KKT system after 1390 iterations", "closed-chain statics did
not converge"). When that happens, :func:`explain_failure` asks the linear
model, which knows the range of the gains, before the error reaches the user:

* **a gain outside the sampled loop's stable range.** The loop of the hybrid
  law linearised at the pair's rest (:func:`~flexarm.control.scenario.linear_loop.sampled_loop`,
  eq. 34) has spectral radius :math:`\\rho \\ge 1` with the run's gains. The
  gain named is the first of ``K_hp``, ``K_i`` (integral law), ``K_zp`` whose
  removal makes the loop stable; its stable range comes from a bisection on
  :math:`\\rho` (:func:`~flexarm.control.scenario.linear_loop.k_hp_stability_limit`
  for ``K_hp``; the paper's law has a pole at :math:`z = -K_{hp}`, so its range
  is :math:`0 \\le K_{hp} < 1`). ``K_hp = 2`` is then
  ``K_hp: got 2, expected a force gain in the sampled loop's stable range
  0 <= K_hp < 1.000 ...``;
* **a target the joints cannot exert:** the internal wrench asked for needs,
  held at the start, joint torques :math:`J_{D\\theta}^T h_d` above the URDF's
  effort limits, or above :data:`TORQUE_LIMIT` where it gives none;
* otherwise the solver's error stands.

It runs only on failure (a linearisation, tens of milliseconds to a second),
so a run that works costs nothing more and a sweep still maps an unstable gain
whose run does not fail as unstable.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flexarm.exceptions import FlexarmError, InvalidInputError

__all__ = ["TORQUE_LIMIT", "explain_failure"]

#: Joint torque above which a target is named where the URDF gives no effort limit [N m].
TORQUE_LIMIT = 1e5
#: Width of the final bracket of a gain's stability limit (relative) [-].
_TOL = 1e-3


def _radius(plant, system, gain, exp, law) -> float:
    from flexarm.control.scenario.linear_loop import experiment_controller, sampled_loop

    with np.errstate(all="ignore"):
        radius = sampled_loop(plant, experiment_controller(system, gain, exp, law)).spectral_radius
    return radius if np.isfinite(radius) else np.inf


def _stable_limit(plant, system, gain, exp, law, field: str) -> float:
    """The value of gain ``field`` where the loop loses stability, by bisection from 0."""
    lo, hi = 0.0, float(getattr(exp, field))
    while hi - lo > _TOL * max(hi, 1e-12):
        mid = 0.5 * (lo + hi)
        stable = _radius(plant, system, gain, dataclasses.replace(exp, **{field: mid}), law) < 1
        lo, hi = (mid, hi) if stable else (lo, mid)
    return 0.5 * (lo + hi)


def _gain_error(system, servo_gain, exp, law, cause: str) -> InvalidInputError | None:
    """The gain outside the sampled loop's stable range, or ``None`` if the loop is stable."""
    from flexarm.control.scenario.linear_plant import LinearPlant
    from flexarm.linearize import linearize, rest_operating_point

    point = rest_operating_point(system, servo_gain)
    plant = LinearPlant(system, linearize(system, point), exp.control_period)
    radius = _radius(plant, system, servo_gain, exp, law)
    if radius < 1.0:
        return None
    fields = ("K_hp", "K_i", "K_zp") if law == "integral" else ("K_hp", "K_zp")
    for field in fields:
        if getattr(exp, field) <= 0.0:
            continue
        zero = dataclasses.replace(exp, **{field: 0.0})
        if _radius(plant, system, servo_gain, zero, law) >= 1.0:
            continue
        limit = _stable_limit(plant, system, servo_gain, exp, law, field)
        return InvalidInputError(
            field,
            getattr(exp, field),
            f"a gain in the sampled loop's stable range 0 <= {field} < {limit:.3f} "
            f"({law} law, the other gains as given)",
            f"the loop linearised at the rest has spectral radius {radius:.3g} >= 1 with it; "
            f"the run failed: {cause}",
        )
    return InvalidInputError(
        "K_zp",
        exp.K_zp,
        "gains in the sampled loop's stable range",
        f"the loop linearised at the rest has spectral radius {radius:.3g} >= 1 with "
        f"K_zp = {exp.K_zp:g}, K_hp = {exp.K_hp:g}, K_i = {exp.K_i:g}; the run failed: {cause}",
    )


def _target_error(system, servo_gain, exp, law, cause: str) -> InvalidInputError | None:
    """The internal wrench target, if holding it needs more torque than the joints give."""
    from flexarm.control.scenario.experiment import theta_names
    from flexarm.control.scenario.linear_loop import experiment_controller
    from flexarm.state import SystemState

    ctrl = experiment_controller(system, servo_gain, exp, law)
    J = ctrl.task_jacobian(SystemState(system, system.q0))
    h_d = np.zeros(12)
    h_d[6:] = exp.internal_wrench()
    tau = np.abs(J.T @ ((1.0 - np.asarray(ctrl.selection)) * h_d))
    effort = np.asarray(system.model.effortLimit)[system.fmodel.theta_idx_v]
    known = np.isfinite(effort) & (effort > 0)
    limit = np.where(known, effort, TORQUE_LIMIT)
    j = int(np.argmax(tau / limit))
    if tau[j] <= limit[j]:
        return None
    field = "internal_force" if np.any(h_d[6:9]) else "internal_moment"
    source = "its effort limit" if known[j] else f"{TORQUE_LIMIT:g} N m (no effort limit given)"
    return InvalidInputError(
        field,
        getattr(exp, field),
        "an internal wrench the joints can exert",
        f"holding it at the start needs {tau[j]:.4g} N m at joint {theta_names(system)[j]!r}, "
        "above "
        f"{source} {limit[j]:.4g} N m; the run failed: {cause}",
    )


def explain_failure(system, servo_gain, exp, law: str, controller, exc: FlexarmError):
    """The input that made a run fail (module docstring), or ``None`` to keep ``exc``.

    Args:
        system: The run's cooperative system.
        servo_gain: :math:`\\Lambda` [N m s/rad].
        exp: The run's experiment.
        law: ``"paper"`` or ``"integral"``.
        controller: The run's ``controller=`` (only the hybrid law, ``None`` or
            ``"hybrid"``, is linearised).
        exc: The solver's error.
    """
    if controller not in (None, "hybrid") or law not in ("paper", "integral"):
        return None
    cause = str(exc)
    try:
        return _gain_error(system, servo_gain, exp, law, cause) or _target_error(
            system, servo_gain, exp, law, cause
        )
    except (FlexarmError, ArithmeticError, np.linalg.LinAlgError):
        return None  # the linear model cannot say: the solver's error stands
