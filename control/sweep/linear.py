"""The linear model's verdict on a sweep point: the sampled loop's spectral radius.

A run only tells about its own length: a pole just outside the unit circle
(the paper's law has one at :math:`z = -K_{hp}`, so its alternating part grows
by :math:`K_{hp}` per sample) needs many seconds to show. Each sweep point
therefore also gets the spectral radius of the sampled closed loop linearised
at the pair's rest operating point
(:func:`flexarm.control.scenario.linear_loop.sampled_loop`, eq. 34 with the hybrid
controller of the point's gains, sample time and law); the loop is
asymptotically stable when it is below 1.

The linear plant (linearisation and zero-order hold) depends only on the
system and the sample time, so it is built once per worker for each
``(model, control_period)`` and reused for every gain of a sweep.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm.control.scenario.linear_loop import experiment_controller, sampled_loop
from flexarm.control.scenario.linear_plant import LinearPlant
from flexarm.control.scenario.servo import VelocityServo
from flexarm.exceptions import FlexarmError
from flexarm.linearize import linearize, rest_operating_point

__all__ = ["loop_spectral_radius"]

_PLANTS: dict = {}


def _plant(system, key, control_period: float) -> LinearPlant:
    cache_key = (key, control_period)
    plant = _PLANTS.get(cache_key)
    if plant is None:
        gain = VelocityServo.adam().gain
        point = rest_operating_point(system, gain)
        plant = _PLANTS[cache_key] = LinearPlant(system, linearize(system, point), control_period)
    return plant


def loop_spectral_radius(system, point) -> float:
    """:math:`\\max|z|` of the point's sampled closed loop (NaN if it cannot be linearised).

    Args:
        system: The point's (cached) cooperative system.
        point: The :class:`~flexarm.control.sweep.runner.SweepPoint`.
    """
    exp = point.experiment
    try:
        with np.errstate(all="ignore"):
            plant = _plant(system, point.model, exp.control_period)
            gain = VelocityServo.adam().gain
            ctrl = experiment_controller(system, gain, exp, point.law)
            radius = sampled_loop(plant, ctrl).spectral_radius
    except (FlexarmError, ArithmeticError, np.linalg.LinAlgError):
        return math.nan
    return radius if math.isfinite(radius) else math.nan
