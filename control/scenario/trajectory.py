"""Reference trajectories for the object."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector, check_positive

__all__ = ["QuinticTrajectory"]


@dataclass(frozen=True, eq=False)
class QuinticTrajectory:
    """Straight-line quintic motion of the object's position, orientation held.

    .. math::

        p(t) = p_0 + (p_1 - p_0)\\,s(\\tau),\\quad
        s = 10\\tau^3 - 15\\tau^4 + 6\\tau^5,\\quad \\tau = \\mathrm{clip}((t - t_0)/T, 0, 1)

    Attributes:
        start: Start position of the object centre, world frame [m].
        goal: Goal position [m].
        t0: Start time [s].
        duration: Motion time :math:`T` [s]; the goal is held afterwards.
    """

    start: np.ndarray
    goal: np.ndarray
    t0: float
    duration: float

    def __post_init__(self):
        object.__setattr__(self, "start", as_finite_vector("trajectory.start", self.start, 3))
        object.__setattr__(self, "goal", as_finite_vector("trajectory.goal", self.goal, 3))
        object.__setattr__(self, "duration", check_positive("trajectory.duration", self.duration))
        t0 = float(self.t0)
        if not np.isfinite(t0) or t0 < 0:
            raise InvalidInputError("trajectory.t0", self.t0, "a finite time >= 0 [s]")
        object.__setattr__(self, "t0", t0)

    def _progress(self, t: float) -> float:
        """:math:`s(\\tau)` at ``t`` [-]."""
        tau = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)

    def _rate(self, t: float) -> float:
        """:math:`\\dot s` at ``t`` [1/s] (0 outside the motion)."""
        tau = (t - self.t0) / self.duration
        if tau <= 0.0 or tau >= 1.0:
            return 0.0
        return 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration

    def position(self, t: float) -> np.ndarray:
        """Desired position at ``t`` [m]."""
        return self.start + (self.goal - self.start) * self._progress(t)

    def velocity(self, t: float) -> np.ndarray:
        """Desired velocity at ``t`` [m/s]."""
        ds = self._rate(t)
        if ds == 0.0:
            return np.zeros(3)
        return (self.goal - self.start) * ds

    def positions(self, ts) -> np.ndarray:
        """:meth:`position` at each time of ``ts``, ``(n, 3)`` [m] (the same values, bit for bit)."""
        return self._positions(self._progresses(ts))

    def velocities(self, ts) -> np.ndarray:
        """:meth:`velocity` at each time of ``ts``, ``(n, 3)`` [m/s] (the same values)."""
        return self._velocities(self._rates(ts))

    def sampled(self, n: int, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times ``k * period`` of ``n`` samples [s], :meth:`positions` [m] and :meth:`velocities` [m/s].

        The progress and rate at those times depend on :attr:`t0`, :attr:`duration` and
        the grid only: found once per grid (:func:`_progress_on_grid`).
        """
        t = np.arange(n) * period
        s, ds = _progress_on_grid(self.t0, self.duration, int(n), float(period))
        return t, self._positions(s), self._velocities(ds)

    def _positions(self, s) -> np.ndarray:
        return self.start + (self.goal - self.start) * s[:, None]

    def _velocities(self, ds) -> np.ndarray:
        out = (self.goal - self.start) * ds[:, None]
        out[ds == 0.0] = 0.0
        return out

    def _taus(self, ts) -> np.ndarray:
        """:math:`(t - t_0)/T` at each time of ``ts`` [-], as :meth:`_progress` forms it."""
        return (np.ravel(np.asarray(ts, dtype=float)) - self.t0) / self.duration

    def _progresses(self, ts) -> np.ndarray:
        """:meth:`_progress` at each time of ``ts``, bit for bit.

        The clip as Python's ``min(max(x, 0.0), 1.0)`` takes it (which operand wins a
        tie), the powers by Python's own ``**`` (the C library's ``pow``: NumPy's power
        may take another routine), the rest elementwise in the same order.
        """
        x = self._taus(ts)
        x = np.where(0.0 > x, 0.0, x)
        tau = np.where(1.0 < x, 1.0, x)
        cube = np.array([v**3 for v in tau.tolist()], dtype=float)
        return cube * (10.0 - 15.0 * tau + 6.0 * tau * tau)

    def _rates(self, ts) -> np.ndarray:
        """:meth:`_rate` at each time of ``ts``, bit for bit (as :meth:`_progresses`)."""
        tau = self._taus(ts)
        inside = ~((tau <= 0.0) | (tau >= 1.0))
        out = np.zeros(tau.size)
        t_in = tau[inside]
        sq = np.array([v**2 for v in t_in.tolist()], dtype=float)
        sq_rest = np.array([v**2 for v in (1.0 - t_in).tolist()], dtype=float)
        out[inside] = 30.0 * sq * sq_rest / self.duration
        return out

    def samples(self, n: int = 50) -> np.ndarray:
        """``n`` positions along the motion, for workspace checks [m] (progress once per grid)."""
        return self._positions(_progress_along(self.t0, self.duration, int(n)))


@functools.lru_cache(maxsize=16)
def _progress_on_grid(t0: float, duration: float, n: int, period: float):
    """:math:`s` and :math:`\\dot s` [1/s] at ``k * period``, ``k < n``: read-only, once per grid."""
    shape = QuinticTrajectory(np.zeros(3), np.zeros(3), t0, duration)
    t = np.arange(n) * period
    s, ds = shape._progresses(t), shape._rates(t)
    s.flags.writeable = ds.flags.writeable = False
    return s, ds


@functools.lru_cache(maxsize=16)
def _progress_along(t0: float, duration: float, n: int):
    """:math:`s` at ``t0 + linspace(0, duration, n)``: read-only, once per grid."""
    shape = QuinticTrajectory(np.zeros(3), np.zeros(3), t0, duration)
    s = shape._progresses(t0 + np.linspace(0.0, duration, n))
    s.flags.writeable = False
    return s
