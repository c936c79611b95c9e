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
* ``stable`` and ``reason``: see :class:`StabilityBounds`.

The paper gives no stability criterion for the nonlinear runs; the bounds
below are flexarm's, chosen from the nominal ADAM run (peak deflection about
2 mm, closure error about 1e-8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flexarm.validation import check_positive

from ..scenario import Experiment, ExperimentResult

__all__ = ["METRIC_NAMES", "PointMetrics", "StabilityBounds", "point_metrics"]


@dataclass(frozen=True)
class StabilityBounds:
    """When a run counts as unstable, and how long a point may run.

    A run is unstable when it raises a flexarm error (for instance ProxSuite
    failing on a diverging state, or a singular Jacobian), when its state turns
    non-finite, when a deflection or the closure error passes its bound, when
    the :math:`F_{rx}` oscillation grows over the last two seconds, or when it
    runs past ``max_wall_time``.

    Attributes:
        max_deflection: Largest admissible link deflection [m] (25× ADAM's nominal peak).
        max_closure_error: Largest admissible loop-closure error [m or rad].
        growth_ratio: The peak-to-peak :math:`F_{rx}` of the last second above this
            factor times that of the second before it counts as growing [-] ...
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

    @classmethod
    def failed(cls, reason: str) -> PointMetrics:
        """The metrics of a run that stopped early: NaN values, ``stable=False``."""
        nan = math.nan
        return cls(nan, nan, nan, nan, nan, nan, nan, nan, False, reason)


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


def _growing(t: np.ndarray, y: np.ndarray, target: float, bounds: StabilityBounds) -> str:
    end = t[-1]
    if end - t[0] < 2.0:
        return ""
    tol = 1e-9
    last = y[t >= end - 1.0 - tol]
    prev = y[(t >= end - 2.0 - tol) & (t < end - 1.0 - tol)]
    ptp_last, ptp_prev = float(np.ptp(last)), float(np.ptp(prev))
    floor = bounds.growth_floor * max(abs(target), 1e-9)
    if ptp_last > floor and ptp_last > bounds.growth_ratio * ptp_prev:
        return (
            f"F_rx oscillation growing: peak-to-peak {ptp_last:.4g} N in the last second "
            f"vs {ptp_prev:.4g} N in the second before"
        )
    return ""


def point_metrics(
    result: ExperimentResult, experiment: Experiment, bounds: StabilityBounds | None = None
) -> PointMetrics:
    """The sweep metrics of one finished run (see the module docstring).

    Args:
        result: The run.
        experiment: Its parameters (targets ``internal_force`` [N], ``internal_moment`` [N m]).
        bounds: Stability bounds (default :class:`StabilityBounds`).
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
        return PointMetrics.failed(f"non-finite state at t = {first:.3f} s")
    F_last, N_last = float(np.mean(F[last])), float(np.mean(N[last]))
    F_d, N_d = experiment.internal_force, experiment.internal_moment
    overshoot, settling = _step_response(t, F, F_last, 1e-6 * max(abs(F_d), 1.0))
    reason = ""
    if peak > bounds.max_deflection:
        reason = f"peak deflection {peak:.4g} m > {bounds.max_deflection:g} m"
    elif closure > bounds.max_closure_error:
        reason = f"closure error {closure:.4g} > {bounds.max_closure_error:g}"
    else:
        reason = _growing(t, F, F_d, bounds)
    return PointMetrics(
        F_last,
        N_last,
        F_last - F_d,
        N_last - N_d,
        overshoot,
        settling,
        peak,
        closure,
        not reason,
        reason,
    )
