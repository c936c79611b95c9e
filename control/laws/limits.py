"""The QP law's bounds as limit objects: one box on the joint command per limit.

:class:`~flexarm.control.laws.qp_law.QPHybridController` bounds its command
:math:`x` [rad/s] by a list of :class:`Limit` objects, as mink lists its limits.
Each gives, per actuated joint and at each sample, an interval
:math:`[l_i, u_i]` of joint rates (:meth:`Limit.interval`). The built-in ones,
from the URDF limits (:class:`~flexarm.control.laws.interface.JointLimits`):

* :class:`VelocityLimit`: :math:`|x| \\le (1 - m_v)\\,\\dot\\theta_{max}`
  (``velocity_margin`` :math:`m_v`);
* :class:`PositionLimit`, a velocity bound over the next sample:
  :math:`k_p(\\theta_{min} + m_p - \\theta)/T_s \\le x \\le k_p(\\theta_{max} - m_p - \\theta)/T_s`
  (``position_margin`` :math:`m_p` [rad], ``position_gain`` :math:`k_p`);
* :class:`EffortLimit`: the servo torque of eq. (24) with the sample torque,
  :math:`|\\Lambda(x - \\dot\\theta) + g_\\theta| \\le \\tau_{max}`.

The law's default is ``[VelocityLimit(), PositionLimit()]``, with
:class:`EffortLimit` after them when ``effort_limits`` is set
(:func:`default_limits`, what a configuration's ``[qp]`` table builds).

**Earlier limits win.** The box starts at :math:`\\pm` :data:`UNBOUNDED_RATE`
and each limit in list order is clipped into the box of those before it,

.. math::

    l \\leftarrow \\mathrm{clip}(l_i, l, u), \\qquad u \\leftarrow \\mathrm{clip}(u_i, l, u)

(the new lower bound first), so that the box is always consistent and the QP
always feasible: where two limits conflict the later one gives way (the
position bound to the velocity bound near a limit it is beyond, the effort
bound to both). Where each step keeps a box of positive width, the result is
the intersection of the intervals, and a command lies strictly inside it
exactly when it lies strictly inside every interval (:meth:`Limit.inside`,
which the law uses to skip the solve). Each bound records the kind of the last
limit that moved it (:data:`BOUND_KINDS`; a user's limit adds its
:attr:`Limit.kind`).

A limit of your own subclasses :class:`Limit` and writes :meth:`Limit.interval`;
its intervals are checked at every sample (``limits[i].interval``), flexarm's own
are not.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from flexarm.control.laws.interface import JointLimits, trusted_output
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive

__all__ = [
    "BOUND_KINDS",
    "UNBOUNDED_RATE",
    "EffortLimit",
    "Limit",
    "LimitList",
    "LimitSetup",
    "PositionLimit",
    "VelocityLimit",
    "default_limits",
]

#: Where each bound comes from (the index is what :class:`LimitList.bounds` records).
BOUND_KINDS = ("none", "velocity", "position", "effort")
#: Bound used for a joint without any limit [rad/s].
UNBOUNDED_RATE = 1e6


class LimitSetup(NamedTuple):
    """The law's fixed data, given to :meth:`Limit.setup`.

    Attributes:
        joint_limits: The URDF limits of the actuated joints.
        control_period: :math:`T_s` [s].
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
    """

    joint_limits: JointLimits
    control_period: float
    servo_gain: np.ndarray


class Limit:
    """Base class of a bound of the QP law's command (module docstring).

    Attributes:
        kind: The name its bounds are recorded under (:data:`BOUND_KINDS`).
        uses_sample_torque: :meth:`interval` reads the sample torque (the law then
            supplies it where the loop gave none).
        rate_bound: :math:`\\bar v` ``(n_theta,)`` [rad/s] of a symmetric velocity
            bound :math:`|x| \\le \\bar v`, or ``None`` (the plan's re-timing keeps
            the joints below it).
    """

    kind: str = "user"
    uses_sample_torque: bool = False
    rate_bound: np.ndarray | None = None

    def setup(self, law: LimitSetup) -> None:
        """Form what the limit needs (at the law's construction; again if its limits change)."""

    def interval(self, theta, theta_dot, sample_torque) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` bounds of :math:`x` ``(n_theta,)`` [rad/s] at a sample.

        Args:
            theta: Joint angles ``(n_theta,)`` [rad].
            theta_dot: Joint rates ``(n_theta,)`` [rad/s].
            sample_torque: The sample torque :math:`g_\\theta` [N m], or ``None``.
        """
        raise NotImplementedError(f"{type(self).__name__}.interval")

    def inside(self, theta, theta_dot, sample_torque, command) -> bool:
        """Whether ``command`` [rad/s] lies strictly inside :meth:`interval` on every joint.

        flexarm's own limits override it with the same test in float math; a
        user's limit is tested on its checked :meth:`interval`.
        """
        lo, hi = self.interval(theta, theta_dot, sample_torque)
        return bool(np.all((command > lo) & (command < hi)))


class VelocityLimit(Limit):
    """:math:`|x| \\le (1 - m_v)\\,\\dot\\theta_{max}` (at most :data:`UNBOUNDED_RATE`).

    Args:
        margin: :math:`m_v`, the fraction of the velocity limit kept free, in [0, 1).
    """

    kind = "velocity"

    def __init__(self, margin: float = 0.15):
        if isinstance(margin, bool) or not isinstance(margin, numbers.Real) or not 0 <= margin < 1:
            raise InvalidInputError("velocity_margin", margin, "a fraction in [0, 1)")
        self.margin = float(margin)

    def setup(self, law: LimitSetup) -> None:
        v = law.joint_limits.velocity
        self.rate_bound = np.minimum((1.0 - self.margin) * v, UNBOUNDED_RATE)
        self._lower = -self.rate_bound
        self._bound_list = self.rate_bound.tolist()

    @trusted_output
    def interval(self, theta, theta_dot, sample_torque) -> tuple[np.ndarray, np.ndarray]:
        return self._lower, self.rate_bound

    def inside(self, theta, theta_dot, sample_torque, command) -> bool:
        for c, v in zip(command.tolist(), self._bound_list, strict=True):
            if not -v < c < v:  # a NaN fails
                return False
        return True


class PositionLimit(Limit):
    """:math:`k_p(\\theta_{min} + m_p - \\theta)/T_s \\le x \\le k_p(\\theta_{max} - m_p - \\theta)/T_s`.

    Args:
        margin: :math:`m_p` [rad or m] kept from each position limit (>= 0).
        gain: :math:`k_p` in (0, 1] [-]: how gently a joint nears its limit.

    Attributes:
        rate_gain: :math:`k_p/T_s` [1/s] (after setup).
        lower: :math:`\\theta_{min} + m_p` ``(n_theta,)`` [rad] (``-inf``: none).
        upper: :math:`\\theta_{max} - m_p` [rad] (``inf``: none).
    """

    kind = "position"

    def __init__(self, margin: float = 0.05, gain: float = 0.1):
        self.margin = check_positive("position_margin", margin, allow_zero=True)
        if isinstance(gain, bool) or not isinstance(gain, numbers.Real) or not 0 < gain <= 1:
            raise InvalidInputError("position_gain", gain, "a gain in (0, 1]")
        self.gain = float(gain)

    def setup(self, law: LimitSetup) -> None:
        lim = law.joint_limits
        self.rate_gain = self.gain / law.control_period
        self.lower = lim.lower + self.margin
        self.upper = lim.upper - self.margin
        self._finite = bool(np.isfinite(self.lower).all() and np.isfinite(self.upper).all())
        self._lists = tuple(zip(self.lower.tolist(), self.upper.tolist(), strict=True))

    @trusted_output
    def interval(self, theta, theta_dot, sample_torque) -> tuple[np.ndarray, np.ndarray]:
        k = self.rate_gain
        if self._finite:  # no 0 * inf or inf - inf possible: no errstate needed
            return k * (self.lower - theta), k * (self.upper - theta)
        with np.errstate(invalid="ignore"):  # -inf - theta for unbounded joints
            return k * (self.lower - theta), k * (self.upper - theta)

    def inside(self, theta, theta_dot, sample_torque, command) -> bool:
        """:meth:`Limit.inside` in float math, rounded as :meth:`interval` (no errstate needed)."""
        k = self.rate_gain
        th = np.asarray(theta, dtype=float).tolist()
        for c, t, (lo, up) in zip(command.tolist(), th, self._lists, strict=True):
            if not k * (lo - t) < c < k * (up - t):
                return False
        return True


class EffortLimit(Limit):
    """:math:`|\\Lambda(x - \\dot\\theta) + g_\\theta| \\le \\tau_{max}` (URDF effort limits)."""

    kind = "effort"
    uses_sample_torque = True

    def setup(self, law: LimitSetup) -> None:
        self.effort = law.joint_limits.effort
        self.servo_gain = law.servo_gain

    @trusted_output
    def interval(self, theta, theta_dot, sample_torque) -> tuple[np.ndarray, np.ndarray]:
        g = 0.0 if sample_torque is None else sample_torque
        lower = theta_dot + (-self.effort - g) / self.servo_gain
        upper = theta_dot + (self.effort - g) / self.servo_gain
        return lower, upper


def default_limits(
    velocity_margin: float = 0.15,
    position_margin: float = 0.05,
    position_gain: float = 0.1,
    effort_limits: bool = False,
) -> list[Limit]:
    """The QP law's default limits (velocity, position, and effort if asked), in that order.

    Args:
        velocity_margin: :class:`VelocityLimit`'s :math:`m_v` [-].
        position_margin: :class:`PositionLimit`'s :math:`m_p` [rad or m].
        position_gain: :class:`PositionLimit`'s :math:`k_p` [-].
        effort_limits: Add an :class:`EffortLimit`.
    """
    if not isinstance(effort_limits, bool | np.bool_):
        raise InvalidInputError("effort_limits", effort_limits, "True or False")
    limits = [VelocityLimit(velocity_margin), PositionLimit(position_margin, position_gain)]
    return [*limits, EffortLimit()] if effort_limits else limits


class LimitList:
    """A law's limits, set up, combined as the module docstring says.

    Args:
        limits: The limits (each a :class:`Limit`, of no other law).
        setup: The law's fixed data.

    Attributes:
        kinds: :data:`BOUND_KINDS` and the kinds of the user's limits.
        uses_sample_torque: Whether a limit reads the sample torque.
    """

    def __init__(self, limits: Sequence[Limit], setup: LimitSetup):
        if isinstance(limits, Limit | str) or not isinstance(limits, Sequence):
            raise InvalidInputError("limits", limits, "a list of Limit objects")
        self.limits = tuple(limits)
        kinds = list(BOUND_KINDS)
        for i, limit in enumerate(self.limits):
            if not isinstance(limit, Limit):
                raise InvalidInputError(
                    f"limits[{i}]", limit, "a Limit (flexarm.control.laws.limits)"
                )
            if getattr(limit, "_flexarm_law", False):
                raise InvalidInputError(
                    f"limits[{i}]", limit, "a limit of no other law (one per law)"
                )
            if not isinstance(limit.kind, str):
                raise InvalidInputError(f"limits[{i}].kind", limit.kind, "a name")
            if limit.kind not in kinds:
                kinds.append(limit.kind)
        self.kinds = tuple(kinds)
        self.uses_sample_torque = any(limit.uses_sample_torque for limit in self.limits)
        self.setup(setup)
        for limit in self.limits:
            limit._flexarm_law = True  # set up for this law: no other may take it

    def setup(self, setup: LimitSetup) -> None:
        """Set every limit up (again) for ``setup``'s joint limits."""
        n = setup.servo_gain.size
        self._n = n
        for limit in self.limits:
            limit.setup(setup)
        self._rows = tuple(
            (limit, self.kinds.index(limit.kind), _field(i, limit))
            for i, limit in enumerate(self.limits)
        )
        caps = [lim.rate_bound for lim in self.limits if isinstance(lim, VelocityLimit)]
        self._base_box = not caps  # without a velocity limit, the +-UNBOUNDED_RATE box acts
        bounds = [lim.rate_bound for lim in self.limits if lim.rate_bound is not None]
        if not bounds:
            self.velocity_bound = np.full(n, UNBOUNDED_RATE)
        else:
            self.velocity_bound = bounds[0] if len(bounds) == 1 else np.minimum.reduce(bounds)

    def __iter__(self):
        return iter(self.limits)

    def __len__(self) -> int:
        return len(self.limits)

    def find(self, cls) -> Limit | None:
        """The first limit of class ``cls``, or ``None``."""
        return next((lim for lim in self.limits if isinstance(lim, cls)), None)

    def bounds(self, theta, theta_dot, sample_torque=None) -> tuple:
        """``(lower, upper, lower_kind, upper_kind)`` of a sample (module docstring)."""
        lo = np.full(self._n, -UNBOUNDED_RATE)
        hi = np.full(self._n, UNBOUNDED_RATE)
        lo_kind, hi_kind = np.zeros(self._n, dtype=int), np.zeros(self._n, dtype=int)
        for limit, index, field in self._rows:
            l_i, u_i = limit.interval(theta, theta_dot, sample_torque)
            if field is not None:
                l_i, u_i = _checked_interval(field, l_i, u_i, self._n)
            new_lo = np.clip(l_i, lo, hi)
            new_hi = np.clip(u_i, new_lo, hi)
            lo_kind = np.where(new_lo > lo, index, lo_kind)
            hi_kind = np.where(new_hi < hi, index, hi_kind)
            lo, hi = new_lo, new_hi
        return lo, hi, lo_kind, hi_kind

    def inside(self, theta, theta_dot, sample_torque, command) -> bool:
        """Whether ``command`` [rad/s] lies strictly inside the box of :meth:`bounds`."""
        if self._base_box and not bool(np.all(np.abs(command) < UNBOUNDED_RATE)):
            return False
        for limit, _, field in self._rows:
            if field is None:
                inside = limit.inside(theta, theta_dot, sample_torque, command)
            else:  # a user's limit: its checked interval
                lo, hi = _checked_interval(
                    field, *limit.interval(theta, theta_dot, sample_torque), self._n
                )
                inside = bool(np.all((command > lo) & (command < hi)))
            if not inside:
                return False
        return True


def _field(i: int, limit: Limit) -> str | None:
    """``limits[i].interval`` for a user's limit (checked per sample), ``None`` for flexarm's."""
    trusted = getattr(type(limit).interval, "_flexarm_trusted_output", False)
    return None if trusted else f"limits[{i}].interval"


def _checked_interval(field: str, lower, upper, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of a user's limit as float ``(n,)`` arrays, no NaN (``+-inf``: none)."""
    expected = f"two ({n},) arrays of bounds [rad/s] (no NaN)"
    out = []
    for value in (lower, upper):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(field, value, expected) from exc
        if arr.shape != (n,) or np.isnan(arr).any():
            raise InvalidInputError(field, value, expected)
        out.append(arr)
    return out[0], out[1]
