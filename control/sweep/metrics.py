"""What a sweep reports for one run: steady state, step response, deflection, stability.

From one :class:`~flexarm.control.ExperimentResult` and its
:class:`~flexarm.control.Experiment`, :func:`point_metrics` computes

* ``F_rx_last``, ``N_rz_last``: the internal force [N] and moment [N m] averaged
  over the last second (over the whole run if it is shorter), and their
  steady-state errors ``F_rx_error = F_rx_last - F_d`` and ``N_rz_error``;
* ``F_rx_overshoot`` [-]: the largest excursion of :math:`F_{rx}` beyond its final
  value, as a fraction of the step from its first sample to the final value
  (the final value is ``F_rx_last``; the paper's law settles at
  :math:`K_{hp}/(1+K_{hp})` of the target, so overshoot and settling are measured
  against where the run settles, not against the target);
* ``F_rx_settling_time`` [s]: the first time after which :math:`F_{rx}` stays
  within 2 % of that step around the final value (NaN if it leaves the band in
  the last sample or the step is zero);
* ``peak_deflection`` [m]: the largest absolute link deflection;
* ``max_closure_error`` [m or rad]: the largest loop-closure error;
* ``stable`` and ``reason``: see :class:`StabilityBounds`; ``stable`` needs
  both verdicts: the run's (``run_stable``: no error, finite, within the
  bounds, no channel's oscillation growing) and the linear model's
  (``spectral_radius`` < 1, the sampled closed loop linearised at the rest
  point, :mod:`~flexarm.control.sweep.linear`); where they disagree the
  reason says so;
* ``spectral_radius`` [-] and ``run_stable``.

The growth test looks at every reported channel: the six internal-wrench
components, the pose (``x_a``, ``y_a``, ``gamma_a``) and every deflection,
each by its alternating part (a second difference, which ignores the
motion's smooth trend), against a floor in the channel's unit: 2 % of the
target force or moment (``growth_floor``), 1e-3 of ``max_deflection`` for
lengths (50 µm), and that over ``max_deflection`` in radians for the yaw.

The paper gives no stability criterion for the nonlinear runs; the bounds
below are flexarm's, chosen from the nominal ADAM run (peak deflection about
2 mm, closure error about 1e-8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flexarm.control.scenario.run import Experiment, ExperimentResult
from flexarm.input_checks import check_positive

__all__ = ["METRIC_NAMES", "PointMetrics", "StabilityBounds", "point_metrics"]


@dataclass(frozen=True)
class StabilityBounds:
    """When a run counts as unstable, and how long a point may run.

    A run is unstable when it raises a flexarm error (for instance ProxSuite
    failing on a diverging state, or a singular Jacobian), when its state turns
    non-finite, when a deflection or the closure error passes its bound, when
    the oscillation of any reported channel grows over the last two seconds,
    or when it runs past ``max_wall_time``.

    Attributes:
        max_deflection: Largest admissible link deflection [m] (25× ADAM's nominal peak).
        max_closure_error: Largest admissible loop-closure error [m or rad].
        growth_ratio: A channel's largest alternating part in the last second above
            this factor times that of the second before counts as growing [-] ...
        growth_floor: ... when it also exceeds this fraction of the target's size
            (small ripples within the 2 % band never count) [-].
        max_wall_time: Bound on one point's run time [s].
    """

    max_deflection: float = 0.05
    max_closure_error: float = 1e-3
    growth_ratio: float = 1.05
    growth_floor: float = 0.02
    max_wall_time: float = 120.0

    def __post_init__(self):
        for name in (
            "max_deflection",
            "max_closure_error",
            "growth_ratio",
            "growth_floor",
            "max_wall_time",
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))


class PointMetrics(NamedTuple):
    """The per-point results of a sweep (units in the module docstring)."""

    F_rx_last: float
    N_rz_last: float
    F_rx_error: float
    N_rz_error: float
    F_rx_overshoot: float
    F_rx_settling_time: float
    peak_deflection: float
    max_closure_error: float
    stable: bool
    reason: str
    spectral_radius: float = math.nan
    run_stable: bool = False

    @classmethod
    def failed(cls, reason: str, spectral_radius: float = math.nan) -> PointMetrics:
        """The metrics of a run that stopped early: NaN values, ``stable=False``."""
        nan = math.nan
        reason = _with_linear_verdict(reason, False, spectral_radius)
        return cls(nan, nan, nan, nan, nan, nan, nan, nan, False, reason, spectral_radius, False)


#: Column names of :class:`PointMetrics`.
METRIC_NAMES = PointMetrics._fields


def _step_response(t: np.ndarray, y: np.ndarray, final: float, floor: float):
    step = final - y[0]
    if not abs(step) > floor:
        return math.nan, math.nan
    direction = math.copysign(1.0, step)
    overshoot = max(0.0, float(np.max(direction * (y - final)))) / abs(float(step))
    outside = np.flatnonzero(np.abs(y - final) > 0.02 * abs(step))
    if outside.size == 0:
        return overshoot, float(t[0])
    last = int(outside[-1])
    settling = float(t[last + 1]) if last + 1 < t.size else math.nan
    return overshoot, settling


def _alternating(y: np.ndarray) -> np.ndarray:
    """:math:`|y_k - (y_{k-1} + y_{k+1})/2|` per sample: the oscillating part of ``y``.

    A second difference removes the slow parts (the quintic, the settling, a
    constant offset) and keeps every oscillation in proportion, the
    alternating one of a pole at :math:`z \\approx -1` in full.
    """
    return np.abs(y[1:-1] - 0.5 * (y[:-2] + y[2:]))


def _channels(result: ExperimentResult, experiment: Experiment, bounds: StabilityBounds):
    """``(name, series, floor)`` of every reported channel (floors in the channel's unit)."""
    F_d = float(np.linalg.norm(np.atleast_1d(experiment.internal_force)))
    N_d = float(np.linalg.norm(np.atleast_1d(experiment.internal_moment)))
    force_floor = bounds.growth_floor * max(F_d, 1e-9)
    moment_floor = bounds.growth_floor * max(N_d, 1e-9)
    length_floor = 1e-3 * bounds.max_deflection
    names = ("F_rx", "F_ry", "F_rz", "N_rx", "N_ry", "N_rz")
    for i, name in enumerate(names):
        yield name, result.h[:, 6 + i], force_floor if i < 3 else moment_floor
    for name in ("x_a", "y_a"):
        yield name, result.column(name), length_floor
    yield "gamma_a", result.column("gamma_a"), length_floor / max(bounds.max_deflection, 1e-9)
    for j in range(result.deflections.shape[1]):
        yield f"deflection {j}", result.deflections[:, j], length_floor


def _growing(result: ExperimentResult, experiment: Experiment, bounds: StabilityBounds) -> str:
    """The first channel whose oscillation grows over the last two seconds ("" if none).

    The oscillation of a window is the largest :func:`_alternating` part in it;
    it grows when that of the last second exceeds ``growth_ratio`` times that
    of the second before and the channel's floor.
    """
    t = result.t
    end = t[-1]
    if end - t[0] < 2.0:
        return ""
    tol = 1e-9
    mid = t[1:-1]
    last = mid >= end - 1.0 - tol
    prev = (mid >= end - 2.0 - tol) & (mid < end - 1.0 - tol)
    for name, y, floor in _channels(result, experiment, bounds):
        a = _alternating(y)
        a_last, a_prev = float(np.max(a[last])), float(np.max(a[prev], initial=0.0))
        if a_last > floor and a_last > bounds.growth_ratio * a_prev:
            return (
                f"{name} oscillation growing: {a_last:.4g} in the last second vs "
                f"{a_prev:.4g} in the second before"
            )
    return ""


def _with_linear_verdict(reason: str, run_stable: bool, radius: float) -> str:
    """``reason`` with the linear model's verdict where it disagrees with the run's."""
    if math.isnan(radius):
        return reason
    if run_stable and radius >= 1.0:
        return (
            f"linear loop unstable: spectral radius {radius:.6g} >= 1 "
            "(the run looked stable: a divergence slower than its length)"
        )
    if not run_stable and radius < 1.0:
        return f"{reason} (the linear loop is stable, spectral radius {radius:.6g})"
    return reason


def point_metrics(
    result: ExperimentResult,
    experiment: Experiment,
    bounds: StabilityBounds | None = None,
    spectral_radius: float = math.nan,
) -> PointMetrics:
    r"""The sweep metrics of one finished run (see the module docstring).

    Args:
        result: The run.
        experiment: Its parameters (targets ``internal_force`` [N], ``internal_moment`` [N m]).
        bounds: Stability bounds (default :class:`StabilityBounds`).
        spectral_radius: The linear loop's :math:`\max|z|` at the point
            (:func:`~flexarm.control.sweep.linear.loop_spectral_radius`); NaN: unknown.
    """
    bounds = bounds or StabilityBounds()
    t = result.t
    F, N = result.column("F_rx"), result.column("N_rz")
    last = t >= t[-1] - 1.0 - 1e-9
    peak = float(np.max(np.abs(result.deflections))) if result.deflections.size else 0.0
    closure = float(np.max(result.closure))
    finite = all(
        np.all(np.isfinite(a)) for a in (result.report, result.deflections, result.closure)
    )
    if not finite:
        bad = ~np.all(np.isfinite(result.report), axis=1) | ~np.isfinite(result.closure)
        first = float(t[np.flatnonzero(bad)[0]]) if bad.any() else float(t[0])
        return PointMetrics.failed(f"non-finite state at t = {first:.3f} s", spectral_radius)
    F_last, N_last = float(np.mean(F[last])), float(np.mean(N[last]))
    F_d, N_d = experiment.internal_force, experiment.internal_moment
    overshoot, settling = _step_response(t, F, F_last, 1e-6 * max(abs(F_d), 1.0))
    reason = ""
    if peak > bounds.max_deflection:
        reason = f"peak deflection {peak:.4g} m > {bounds.max_deflection:g} m"
    elif closure > bounds.max_closure_error:
        reason = f"closure error {closure:.4g} > {bounds.max_closure_error:g}"
    else:
        reason = _growing(result, experiment, bounds)
    run_stable = not reason
    linear_stable = not spectral_radius >= 1.0  # NaN (unknown) does not count against
    return PointMetrics(
        F_last,
        N_last,
        F_last - F_d,
        N_last - N_d,
        overshoot,
        settling,
        peak,
        closure,
        run_stable and linear_stable,
        _with_linear_verdict(reason, run_stable, spectral_radius),
        spectral_radius,
        run_stable,
    )
