"""The controller interface: what a sampled law is given and what it returns.

A control law of flexarm's scenario loop (:func:`flexarm.control.run_experiment`,
:mod:`flexarm.control.scenario.sample_loop`) is any object with

* ``control_period`` [s]: the sample time (the command is held, ZOH, in between);
* ``command(sample) -> LawOutput`` (or a bare velocity array): the servo
  velocity command :math:`\\dot\\theta_c` [rad/s] and, optionally, a
  feed-forward torque [N m] held with it over the next period;
* ``reset()``: forget internal state (integrators) before a run.

and optionally ``plan(trajectory)`` (called once before the run with the
planned object trajectory, ``position(t)`` and ``velocity(t)`` [m, m/s], for a
law that looks ahead of the samples, such as the QP law's re-timing,
:mod:`flexarm.control.laws.retiming`), ``sample_torque(state)`` (a model-based torque evaluated at the
sampled configuration *before* the wrist sensors are read, such as gravity
compensation :math:`g_\\theta(q)`; ``None``: none; a law whose
``uses_sample_torque`` is false declares it never gives one, which spares the
compiled path a Python state update per sample) and ``needs_state``
(``True``: the loop gives the sampled :class:`~flexarm.state.SystemState` and
the wrist wrenches on both physics paths). :class:`ControlLaw` is a base class
with those defaults; :class:`SampledLaw` is the same contract as a
``typing.Protocol``.

Each sample the loop gives a :class:`ControlSample`: the time, the task
measurement :math:`z, h, R_a` and :math:`J_{D\\theta}` (eq. 30), the joint angles
and rates, the desired task vectors, the wrist wrenches and the URDF joint
limits (:class:`JointLimits`). The servo (eq. 24) then applies, over the period,

.. math::

    \\tau = \\Lambda(\\dot\\theta_c - \\dot\\theta) + \\tau_{sample}(q_k) + \\tau_{ff,k}

(:math:`\\tau_{sample}` the ``sample_torque`` of the sample, :math:`\\tau_{ff,k}`
the law's feed-forward). The same law runs on both physics paths, compiled
(:class:`flexarm.kernel.StepKernel`) and Python, which give it the same inputs
to rounding.

**Flexible joints** (docs/flexible-joints.md): a robot measures its motor angles and
rates, wrist wrenches and link deflections, not its joint springs' twist: a law is given
the *measured configuration* (:mod:`flexarm.measurement`, the joint springs at rest) for
:math:`z, h, J_{D\\theta}`, its angles and ``state``; ``link_side_sensors``: the true one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from flexarm.control.laws.option_checks import check_joint_limits
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector
from flexarm.joints import bounded_joints, limits_key
from flexarm.state import SystemState
from flexarm.system_cache import system_memo
from flexarm.workspace import (
    U_MATRIX,
    hand_to_stick,
    stick_to_hand,
    task_forces,
    virtual_sticks,
    workspace_position,
)

__all__ = [
    "ControlLaw",
    "ControlSample",
    "JointLimits",
    "LawOutput",
    "LimitExcursions",
    "SampledLaw",
    "TaskMeasurement",
    "add_torques",
    "as_law_output",
    "check_law",
    "hand_wrenches_from_task",
    "has_trusted_output",
    "limit_excursions",
    "measure_task",
    "task_jacobian",
    "task_jacobian_from",
    "trusted_output",
]


class TaskMeasurement(NamedTuple):
    """Task-space quantities at one sample.

    Attributes:
        z: :math:`[{}^0p_a; {}^ap_r]`, ``(12,)`` [m, rad].
        h: :math:`[{}^0f_a; {}^af_r]`, ``(12,)`` [N, N m].
        rotation_object_to_world: :math:`R_a`.
    """

    z: np.ndarray
    h: np.ndarray
    rotation_object_to_world: np.ndarray


class LawOutput(NamedTuple):
    """What a law returns at a sample.

    Attributes:
        velocity_command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
        feedforward_torque: Torque added to the servo's over the next period
            ``(n_theta,)`` [N m], or ``None``.
    """

    velocity_command: np.ndarray
    feedforward_torque: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class JointLimits:
    """URDF limits of the actuated joints, in ``theta_idx_v`` order.

    Attributes:
        lower: Lower position limits ``(n_theta,)`` [rad or m] (``-inf``: none).
        upper: Upper position limits [rad or m] (``+inf``: none).
        velocity: Velocity limits ``(n_theta,)`` [rad/s or m/s] (``inf``: none).
        effort: Effort limits ``(n_theta,)`` [N m or N] (``inf``: none).
        names: The joints' names.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self):
        check_joint_limits(self)  # ordered, no NaN, velocity and effort >= 0

    @classmethod
    def from_system(cls, system: CooperativeSystem) -> JointLimits:
        """The limits Pinocchio read from the URDFs (continuous joints: none), once per system."""
        key = ("joint_limits", cls, *limits_key(system.model))
        return system_memo(system, key, lambda: cls._read(system))

    @classmethod
    def _read(cls, system: CooperativeSystem) -> JointLimits:
        model = system.model
        idx = np.asarray(system.fmodel.theta_idx_v, dtype=int)
        n = idx.size
        lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
        column = {int(iv): k for k, iv in enumerate(idx)}
        _, iv, lo, hi = bounded_joints(model, idx)  # one-coordinate joints, finite limits
        for v, lo_v, hi_v in zip(iv.tolist(), lo, hi, strict=True):
            if hi_v > lo_v:
                lower[column[v]], upper[column[v]] = lo_v, hi_v
        joint_of_v = {model.joints[j].idx_v: j for j in range(1, model.njoints)}
        names = [model.names[joint_of_v[int(iv)]] for iv in idx]
        velocity = np.asarray(model.velocityLimit, dtype=float)[idx].copy()
        effort = np.asarray(model.effortLimit, dtype=float)[idx].copy()
        velocity[~(velocity > 0) | (velocity > 1e300)] = np.inf
        effort[~(effort > 0) | (effort > 1e300)] = np.inf
        for arr in (lower, upper, velocity, effort):
            arr.flags.writeable = False
        return cls(lower, upper, velocity, effort, tuple(names))


@dataclass(frozen=True, eq=False)
class ControlSample:
    """Everything a law is given at one control sample.

    Attributes:
        k: Sample index.
        t: Sample time [s].
        z: Task positions :math:`[{}^0p_a; {}^ap_r]` ``(12,)`` [m, rad].
        h: Task forces :math:`[{}^0f_a; {}^af_r]` ``(12,)`` [N, N m].
        rotation_object_to_world: :math:`R_a` ``(3, 3)``.
        task_jacobian: :math:`J_{D\\theta}` ``(12, n_theta)`` (eq. 30).
        theta: Joint angles ``(n_theta,)`` [rad].
        theta_dot: Joint rates ``(n_theta,)`` [rad/s].
        z_desired: :math:`z_d` ``(12,)`` [m, rad] (orientations as rotation vectors).
        z_desired_velocity: :math:`\\dot z_d` ``(12,)`` [m/s, rad/s].
        h_desired: :math:`h_d` ``(12,)`` [N, N m].
        limits: The URDF joint limits.
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        hand_wrenches: Wrist-sensor wrenches of each hand on the object,
            world-aligned at the hand frames ``(2, 6)`` [N, N m] (``None``
            unless the law ``needs_state``).
        state: The sampled :class:`SystemState` (``None`` unless needed).
        task_svd: Thin SVD ``(U, s, Vt)`` of ``task_jacobian`` when the
            loop computed it (else ``None``: the law computes it).
        sample_torque: The law's ``sample_torque`` at this sample, as the loop
            applied it (``None``: none) [N m].
        z_desired_velocity_next: :math:`\\dot z_d` at the next sample ``(12,)``
            [m/s, rad/s] (the last sample's own at the end of the run; ``None``
            where the loop gives none, e.g. settling before ``t = 0``).
    """

    k: int
    t: float
    z: np.ndarray
    h: np.ndarray
    rotation_object_to_world: np.ndarray
    task_jacobian: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    z_desired: np.ndarray
    z_desired_velocity: np.ndarray
    h_desired: np.ndarray
    limits: JointLimits
    servo_gain: np.ndarray
    hand_wrenches: np.ndarray | None = None
    state: SystemState | None = None
    task_svd: tuple | None = None
    sample_torque: np.ndarray | None = None
    z_desired_velocity_next: np.ndarray | None = None

    @property
    def measurement(self) -> TaskMeasurement:
        """:math:`z, h, R_a` as a :class:`TaskMeasurement`."""
        return TaskMeasurement(self.z, self.h, self.rotation_object_to_world)


@runtime_checkable
class SampledLaw(Protocol):
    """The contract of a sampled law (see the module docstring)."""

    control_period: float

    def command(self, sample: ControlSample) -> LawOutput | np.ndarray:
        """The velocity command [rad/s] (and optional feed-forward torque [N m])."""

    def reset(self) -> None:
        """Forget internal state before a run."""


class ControlLaw:
    """Base class of a sampled law with the optional hooks' defaults.

    Subclass it and write :meth:`command`; set ``control_period`` [s].

    Attributes:
        control_period: Sample time [s].
        needs_state: Give the law the sampled state and wrist wrenches.
    """

    control_period: float
    needs_state: bool = True

    def command(self, sample: ControlSample) -> LawOutput | np.ndarray:
        """The law (to be written by the subclass)."""
        raise NotImplementedError(f"{type(self).__name__}.command")

    def reset(self) -> None:
        """Forget internal state (integrators)."""

    def sample_torque(self, state: SystemState) -> np.ndarray | None:
        """Model torque at the sampled configuration, seen by the sensors [N m] (``None``)."""
        return None

    def log(self) -> dict:
        """Per-sample quantities the law recorded during the run (``{}``)."""
        return {}


def add_torques(a, b):
    """``a + b`` where either may be ``None`` (no torque) [N m]."""
    if b is None:
        return a
    return b if a is None else a + b


def check_law(law) -> None:
    """Raise :class:`InvalidInputError` (field ``controller``) if ``law`` lacks the contract."""
    if not callable(getattr(law, "command", None)):
        raise InvalidInputError(
            "controller", law, "a control law with command(sample) (flexarm.control.laws.interface)"
        )
    period = getattr(law, "control_period", None)
    if isinstance(period, bool) or not isinstance(period, int | float) or not period > 0:
        raise InvalidInputError("controller.control_period", period, "a sample time > 0 [s]")


def trusted_output(command):
    """Mark a law's ``command`` method as returning a valid :class:`LawOutput`.

    For flexarm's own laws, whose command is finite and of the right shape by
    construction; the loop then skips :func:`as_law_output`. A subclass that
    overrides ``command`` without this mark is validated again.
    """
    command._flexarm_trusted_output = True
    return command


def has_trusted_output(law) -> bool:
    """Whether ``law``'s ``command`` is marked by :func:`trusted_output`."""
    return bool(getattr(getattr(type(law), "command", None), "_flexarm_trusted_output", False))


def as_law_output(out, n_theta: int) -> LawOutput:
    """A law's return value as a validated :class:`LawOutput` (field ``controller``)."""
    cmd, tau = out if isinstance(out, LawOutput) else (out, None)
    cmd = as_finite_vector("controller.command", cmd, n_theta)  # no text, dict, bool, complex
    if tau is not None:
        tau = as_finite_vector("controller.feedforward_torque", tau, n_theta)
    return LawOutput(cmd, tau)


def task_jacobian(state: SystemState, rotation_object_to_world=None) -> np.ndarray:
    """:math:`J_{D\\theta} = H U^T \\mathrm{diag}(J_{b1\\theta}, J_{b2\\theta})` (eq. 30), ``(12, n_theta)``.

    Args:
        state: The state.
        rotation_object_to_world: :math:`R_a` if already known (else computed).
    """
    R_a = rotation_object_to_world
    if R_a is None:
        R_a = workspace_position(state).rotation_object_to_world
    return task_jacobian_from(state.J_object, state.system.fmodel.theta_idx_v, R_a)


def task_jacobian_from(object_jacobians, theta, rotation_object_to_world) -> np.ndarray:
    """Eq. (30) from the two object-frame Jacobians ``(2, 6, nv)`` (world-aligned) and :math:`R_a`.

    Args:
        object_jacobians: :math:`J_{b1}, J_{b2}`.
        theta: The actuated joints' velocity indices.
        rotation_object_to_world: :math:`R_a`.
    """
    J = U_MATRIX.T @ np.vstack([object_jacobians[0][:, theta], object_jacobians[1][:, theta]])
    R_a = rotation_object_to_world
    J[6:9] = R_a.T @ J[6:9]
    J[9:12] = R_a.T @ J[9:12]
    return J


def measure_task(state: SystemState, hand_wrenches) -> TaskMeasurement:
    """Task vectors :math:`z` and :math:`h` (eq. 26) from the state and the wrist sensors.

    Args:
        state: The sampled state.
        hand_wrenches: Wrench each hand exerts on the object, world-aligned at the
            hand frame, ``(2, 6)`` [N, N m].
    """
    f_h = np.asarray(hand_wrenches, dtype=float)
    if f_h.shape != (2, 6) or not np.all(np.isfinite(f_h)):
        raise InvalidInputError("hand_wrenches", f_h, "a finite (2, 6) array [N, N m]")
    sticks = virtual_sticks(state)
    f_b = [hand_to_stick(f_h[i], sticks[i]) for i in range(2)]
    h = task_forces(f_b[0], f_b[1])
    wp = workspace_position(state)
    R_a = wp.rotation_object_to_world
    z = wp.z.copy()
    for sl in (slice(6, 9), slice(9, 12)):
        h[sl] = R_a.T @ h[sl]
        z[sl] = R_a.T @ z[sl]
    return TaskMeasurement(z, h, R_a)


def hand_wrenches_from_task(state: SystemState, h, rotation_object_to_world) -> np.ndarray:
    """The wrist wrenches ``(2, 6)`` [N, N m] whose task forces are ``h`` (inverse of eq. 5).

    :math:`f_{b1} = f_a/2 + f_r`, :math:`f_{b2} = f_a/2 - f_r` (internal part
    rotated back to the world by :math:`R_a`), moved to the hand frames.
    """
    R_a = rotation_object_to_world
    f_a = np.asarray(h[:6], dtype=float)
    f_r = np.concatenate([R_a @ h[6:9], R_a @ h[9:12]])
    sticks = virtual_sticks(state)
    return np.array(
        [stick_to_hand(0.5 * f_a + f_r, sticks[0]), stick_to_hand(0.5 * f_a - f_r, sticks[1])]
    )


class LimitExcursions(NamedTuple):
    """How far a run's joints left their limits, per actuated joint.

    Attributes:
        position_count: Samples with the joint outside its position limits ``(n,)``.
        position_depth: Largest distance beyond them ``(n,)`` [rad or m] (0: never).
        velocity_count: Samples with :math:`|\\dot\\theta|` above its limit ``(n,)``.
        velocity_depth: Largest excess of :math:`|\\dot\\theta|` ``(n,)`` [rad/s or m/s].
    """

    position_count: np.ndarray
    position_depth: np.ndarray
    velocity_count: np.ndarray
    velocity_depth: np.ndarray


def limit_excursions(limits: JointLimits, theta, theta_dot) -> LimitExcursions:
    """Count and depth of the excursions of ``theta`` ``(N, n)`` [rad] and ``theta_dot`` [rad/s]."""
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    thd = np.atleast_2d(np.asarray(theta_dot, dtype=float))
    over = np.maximum(th - limits.upper, limits.lower - th)
    over = np.where(np.isfinite(over), over, -np.inf)
    fast = np.abs(thd) - limits.velocity
    return LimitExcursions(
        np.count_nonzero(over > 0, axis=0),
        np.maximum(over.max(axis=0, initial=-np.inf), 0.0),
        np.count_nonzero(fast > 0, axis=0),
        np.maximum(fast.max(axis=0, initial=-np.inf), 0.0),
    )
