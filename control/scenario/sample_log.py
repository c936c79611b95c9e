"""The raw record of a run (:class:`SampleLog`) and how it came to rest (:class:`RestStart`).

Below :mod:`flexarm.control.scenario.sample_loop`, :mod:`flexarm.control.scenario.plants` and
:mod:`flexarm.control.scenario.rest`, which all make or read them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["RestStart", "SampleLog"]


class RestStart(NamedTuple):
    """How a run reached its closed-loop rest before ``t = 0`` (:func:`run_samples`).

    Attributes:
        periods: Control periods simulated before ``t = 0`` (0: the start already
            was at rest).
        acceleration: Largest acceleration at the start, before any settling
            [rad/s^2, m/s^2].
        velocity: Largest velocity left at ``t = 0`` [rad/s, m/s].
    """

    periods: int
    acceleration: float
    velocity: float


class SampleLog(NamedTuple):
    """The raw record of a run, one row per control sample.

    Attributes:
        z: Measured task positions ``(n, 12)`` [m, rad].
        h: Measured task forces ``(n, 12)`` [N, N m].
        rotation_object_to_world: :math:`R_a` ``(n, 3, 3)``.
        f_r: Solver internal force, world-aligned ``(n, 6)`` [N, N m].
        q: Configurations ``(n, nq)`` [rad, m].
        theta_dot: Actuated joint rates ``(n, n_theta)`` [rad/s].
        closure: Largest closure error of the period before ``(n,)`` [m, rad].
        command: Velocity command computed at the sample ``(n, n_theta)`` [rad/s].
        torque: The law's feed-forward torque of each sample ``(n, n_theta)``
            [N m] (zeros where it gave none).
        rest: How the run came to rest before ``t = 0`` (``None``: not settled).
    """

    z: np.ndarray
    h: np.ndarray
    rotation_object_to_world: np.ndarray
    f_r: np.ndarray
    q: np.ndarray
    theta_dot: np.ndarray
    closure: np.ndarray
    command: np.ndarray
    torque: np.ndarray | None = None
    rest: RestStart | None = None
