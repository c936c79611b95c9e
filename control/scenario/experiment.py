"""What every plant of the section-6 experiment shares: its parameters and checks.

:class:`Experiment` (the scenario's parameters, defaults from
:mod:`flexarm.adam.params`), :func:`check_workspace` (the hands stay within
reach along the motion) and :func:`theta_names`. The plants
(:mod:`flexarm.control.scenario.plants`, :mod:`flexarm.control.scenario.linear_plant`,
:mod:`flexarm.control.scenario.compliant_plant`) and the shared set-up
(:mod:`flexarm.control.scenario.run_setup`) import this module;
nothing here imports a plant.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from flexarm.adam.params import PARAMS
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario.experiment_checks import check_experiment, guard_keywords
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive
from flexarm.state import SystemState
from flexarm.system_cache import system_memo
from flexarm.workspace import workspace_position

__all__ = ["PLANTS", "Experiment", "check_workspace", "theta_names"]

#: Plants :func:`run_experiment` can run on, by name: the closed chain with the
#: rigid grasp (the KKT weld), the linear ZOH model of eq. 34, the compliant grasp.
PLANTS = ("nonlinear", "linear", "compliant")


@guard_keywords
@dataclass(frozen=True)
class Experiment:
    """Parameters of the section-6 experiment (defaults: :mod:`flexarm.adam.params`).

    Attributes:
        K_zp: Position gain [1/s].
        K_hp: Force gain [-].
        K_i: Integral gain of the ``"integral"`` law [1/s].
        control_period: Controller sample time [s].
        physics_step: Integration step [s]; ``control_period`` must be a multiple.
        duration: Simulated time [s].
        motion_distance: Forward travel of the object [m].
        motion_duration: Time of the quintic [s].
        internal_force: Desired :math:`{}^aF_{rx}` [N].
        internal_moment: Desired :math:`{}^aN_{rz}` [N m].
        baumgarte_beta: Loop-closure gain of the integrator [-].
        selection: Diagonal of S (1 position, 0 force); default absolute pose
            position-controlled, internal force/moment force-controlled.
        posture_gain: Null-space posture gain :math:`K_n` [1/s] of redundant arms
            (:mod:`flexarm.control.laws.posture`); ``None``: its default, 0: off.
        motion_direction: Direction of the motion in the object's initial
            frame (normalised here); default its y axis, the paper's "motion in y".
        gravity_compensation: Add :math:`g_\\theta(q)` to the servo torque
            (:class:`~flexarm.control.laws.hybrid.SymmetricHybridController`); off, as
            in the paper (ADAM's vertical joints carry no gravity torque).
        velocity_feedforward: Add the motion's velocity :math:`\\dot z_d` to the
            position law (not in the paper; off by default).
        friction_feedforward: Add the URDF joint friction at the command to the
            servo torque (:class:`~flexarm.control.laws.hybrid.SymmetricHybridController`).
        inertia_feedforward: Add the rigid-body torque of the planned motion
            (:mod:`flexarm.control.laws.inertia_feedforward`; not in the paper; off).
        K_zi: Integral gain on the position-controlled directions [1/s] (0: off).
        K_zi_limit: Its anti-windup bound on the added task rate [m/s, rad/s].
        rest_start: Settle the closed loop before ``t = 0`` (:mod:`flexarm.control.scenario.rest`).
        rest_time: Longest settling before ``t = 0`` [s].
        rest_tolerance: Settled when every velocity is below it [rad/s, m/s].

    ``internal_force`` and ``internal_moment`` are either a number (the paper's
    :math:`{}^aF_{rx}` and :math:`{}^aN_{rz}`) or three components in the
    object frame [N], [N m].
    """

    K_zp: float = PARAMS.value("K_zp")
    K_hp: float = PARAMS.value("K_hp")
    K_i: float = PARAMS.value("K_i")
    control_period: float = PARAMS.value("control_period")
    physics_step: float = PARAMS.value("physics_step")
    duration: float = PARAMS.value("scenario_duration")
    motion_distance: float = PARAMS.value("motion_distance")
    motion_duration: float = PARAMS.value("motion_duration")
    internal_force: float = PARAMS.value("desired_internal_force")
    internal_moment: float = PARAMS.value("desired_internal_moment")
    baumgarte_beta: float = PARAMS.value("baumgarte_beta")
    selection: tuple = field(default=(1.0,) * 6 + (0.0,) * 6)
    posture_gain: float | None = None
    motion_direction: tuple = (0.0, 1.0, 0.0)
    gravity_compensation: bool = False
    velocity_feedforward: bool = False
    friction_feedforward: bool = False
    inertia_feedforward: bool = False
    K_zi: float = 0.0
    K_zi_limit: float = 0.05
    rest_start: bool = True
    rest_time: float = 5.0
    rest_tolerance: float = 1e-6

    def __post_init__(self):
        for name, value in check_experiment(self).items():
            object.__setattr__(self, name, value)

    def internal_wrench(self) -> np.ndarray:
        """:math:`[{}^aF_r; {}^aN_r]` desired, ``(6,)`` [N, N m], from the two fields."""
        out = np.zeros(6)
        for sl, value, axis, name in (
            (slice(0, 3), self.internal_force, 0, "internal_force"),
            (slice(3, 6), self.internal_moment, 2, "internal_moment"),
        ):
            arr = np.asarray(value, dtype=float)
            if arr.shape == ():
                out[sl.start + axis] = float(arr)
            elif arr.shape == (3,):
                out[sl] = arr
            else:
                raise InvalidInputError(name, value, "a number or three components")
            if not np.all(np.isfinite(out[sl])):
                raise InvalidInputError(name, value, "finite values")
        return out

    def controller(
        self,
        system: CooperativeSystem,
        servo_gain,
        law: str = "paper",
        K_hp=None,
        cls=SymmetricHybridController,
        extra_terms=(),
        **options,
    ) -> SymmetricHybridController:
        """The hybrid controller (eqs. 26–30) with this experiment's gains and terms.

        The fields beyond the paper become the law's terms
        (:mod:`flexarm.control.laws.terms`), in the order the law sums them:
        velocity feed-forward and the ``K_zi`` integral (task rates), the posture
        task (joint rate), gravity compensation (sample torque), friction and
        inertia feed-forward (feed-forward torques).

        Args:
            system: The cooperative system.
            servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
            law: ``"paper"`` or ``"integral"``.
            K_hp: Force gain [-] replacing :attr:`K_hp` (root loci, sweeps).
            cls: The controller class (a subclass of the hybrid controller, such
                as :class:`~flexarm.control.laws.qp_law.QPHybridController`).
            extra_terms: Terms of your own, summed after the experiment's.
            **options: Further arguments of ``cls`` (the QP law's ``limits``, ...).
        """
        from collections.abc import Sequence

        from flexarm.control import laws

        terms = [
            *([laws.VelocityFeedforward()] if self.velocity_feedforward else []),
            laws.PositionIntegral(self.K_zi, self.K_zi_limit),
            laws.PostureTerm(self.posture_gain),
            *([laws.GravityCompensation()] if self.gravity_compensation else []),
            *([laws.FrictionFeedforward()] if self.friction_feedforward else []),
            *([laws.InertiaFeedforward()] if self.inertia_feedforward else []),
        ]
        if isinstance(extra_terms, laws.Term | str) or not isinstance(extra_terms, Sequence):
            raise InvalidInputError("extra_terms", extra_terms, "a list of Term objects")
        return cls(
            system,
            servo_gain,
            self.selection,
            self.K_zp,
            self.K_hp if K_hp is None else K_hp,
            self.control_period,
            law=law,
            K_i=self.K_i,
            terms=[*terms, *extra_terms],
            **options,
        )

    def steps_per_sample(self) -> int:
        """Physics steps per control sample (validated integer)."""
        check_positive("physics_step", self.physics_step)
        check_positive("control_period", self.control_period)
        ratio = self.control_period / self.physics_step
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * ratio:
            raise InvalidInputError(
                "control_period",
                self.control_period,
                f"a whole multiple of physics_step = {self.physics_step} s",
            )
        return n


def check_workspace(system: CooperativeSystem, trajectory: QuinticTrajectory, q) -> None:
    """Raise if the hands would leave their arms' reach along ``trajectory``.

    The reach of an arm is the sum of the distances between successive joint
    origins from its base to its hand at ``q``; the hands are carried rigidly
    with the object. Raises :class:`InvalidInputError` naming the trajectory.
    The reaches at ``q`` are found once per system and ``q``
    (:func:`flexarm.system_cache.system_memo`).
    """
    q = system.fmodel.check_q(q)
    reaches = system_memo(system, ("arm_reach", q.tobytes()), lambda: _arm_reaches(system, q))
    samples = trajectory.samples()
    for i, (reach, base, offset) in enumerate(reaches):
        # All samples at once (this runs at every run_experiment).
        dists = np.linalg.norm(samples + (offset - base), axis=1)
        far = np.flatnonzero(dists > reach * (1 - 1e-6))
        if far.size:
            p, dist = samples[far[0]], dists[far[0]]
            raise InvalidInputError(
                "trajectory",
                p.tolist(),
                f"object positions keeping hand {i + 1} within its reach ({reach:.3f} m)",
                f"hand would be {dist:.3f} m from its base",
            )


def _arm_reaches(system: CooperativeSystem, q) -> tuple:
    """Per arm at ``q``: its reach [m], its base's origin and the hand's offset from the object [m]."""
    model = system.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    p_obj = workspace_position(SystemState(system, q)).z[:3]
    out = []
    for arm in system.arms:
        chain = []
        j = arm.hand_joint
        while j > 0:
            chain.append(np.array(data.oMi[j].translation))  # copies: data is local
            j = model.parents[j]
        hand = np.array(data.oMf[arm.hand_frame].translation)
        pts = [hand, *chain]
        reach = sum(np.linalg.norm(a - b) for a, b in itertools.pairwise(pts))
        base, offset = chain[-1], hand - p_obj
        base.flags.writeable = offset.flags.writeable = False
        out.append((reach, base, offset))
    return tuple(out)


def theta_names(system: CooperativeSystem) -> tuple[str, ...]:
    """Names of the actuated joints, in the order of ``system.fmodel.theta_idx_v`` (once per system)."""
    return system_memo(system, ("theta_names",), lambda: _theta_names(system))


def _theta_names(system: CooperativeSystem) -> tuple[str, ...]:
    model = system.model
    names = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        for k in range(jm.idx_v, jm.idx_v + jm.nv):
            names[k] = model.names[j]
    return tuple(names[int(k)] for k in system.fmodel.theta_idx_v)
