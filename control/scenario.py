"""The paper's section-6 experiment as a scenario, and ``flexarm reproduce``.

The object moves forward along the object frame's y axis (world ``+x`` for the
ADAM pair) by a quintic of ``motion_distance`` over ``motion_duration``,
starting at ``t = 0``, then holds until ``duration``. From ``t = 0`` the arms
squeeze it with the desired internal force :math:`{}^aF_{rx}` and moment
:math:`{}^aN_{rz}` (a step); the other internal components are 0.
Position-controlled directions: the object's absolute pose (:math:`S = I_6`
on :math:`z_a`); force-controlled: the internal force/moment.

Reported coordinates (CSV, figure) are in the object's initial frame
:math:`\\Sigma_{a}(0)` placed at the world origin: ``x_a`` along the squeeze line
(from hand 1 to hand 2), ``y_a`` forward, ``gamma_a`` the yaw about z;
``F_rx, F_ry, N_rz`` are the internal force/moment in the object frame, read
from the simulated wrist sensors at the control samples.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from flexarm.adam.params import PARAMS
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.integrator import SemiImplicitEuler
from flexarm.joints import limit_violations
from flexarm.kernel import use_kernel
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium
from flexarm.validation import check_positive
from flexarm.workspace import workspace_position

from .hybrid import SymmetricHybridController
from .posture import joint_angles
from .result import (
    CSV_COLUMNS,
    ExperimentResult,
    joint_columns,
    reference_columns,
    report_columns,
    write_csv,
)
from .sample_loop import desired_task, run_samples
from .servo import VelocityServo
from .trajectory import QuinticTrajectory

__all__ = [
    "CSV_COLUMNS",
    "PLANTS",
    "Experiment",
    "ExperimentResult",
    "check_workspace",
    "joint_columns",
    "reference_columns",
    "report_columns",
    "run_experiment",
    "write_csv",
]

#: Plants :func:`run_experiment` can run on.
PLANTS = ("nonlinear", "linear")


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
            (:mod:`flexarm.control.posture`); ``None``: its default, 0: off.
        motion_direction: Direction of the motion in the object's initial
            frame (normalised here); default its y axis, the paper's "motion in y".
        gravity_compensation: Add :math:`g_\\theta(q)` to the servo torque
            (:class:`~flexarm.control.hybrid.SymmetricHybridController`); off, as
            in the paper (ADAM's vertical joints carry no gravity torque).
        velocity_feedforward: Add the motion's velocity :math:`\\dot z_d` to the
            position law (not in the paper; off by default).
        friction_feedforward: Add the URDF joint friction at the command to the
            servo torque (:class:`~flexarm.control.hybrid.SymmetricHybridController`).
        K_zi: Integral gain on the position-controlled directions [1/s] (0: off).
        K_zi_limit: Its anti-windup bound on the added task rate [m/s, rad/s].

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
    K_zi: float = 0.0
    K_zi_limit: float = 0.05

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
        **options,
    ) -> SymmetricHybridController:
        """The hybrid controller (eqs. 26–30) with this experiment's gains and options.

        Args:
            system: The cooperative system.
            servo_gain: Velocity-servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
            law: ``"paper"`` or ``"integral"``.
            K_hp: Force gain [-] replacing :attr:`K_hp` (root loci, sweeps).
            cls: The controller class (a subclass of the hybrid controller, such
                as :class:`~flexarm.control.qp_law.QPHybridController`).
            **options: Further arguments of ``cls``.
        """
        return cls(
            system,
            servo_gain,
            self.selection,
            self.K_zp,
            self.K_hp if K_hp is None else K_hp,
            self.control_period,
            law=law,
            K_i=self.K_i,
            posture_gain=self.posture_gain,
            gravity_compensation=self.gravity_compensation,
            velocity_feedforward=self.velocity_feedforward,
            friction_feedforward=self.friction_feedforward,
            K_zi=self.K_zi,
            K_zi_limit=self.K_zi_limit,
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


#: Experiment fields beyond the paper's scenario (nonlinear plant only).
_GENERIC_FIELDS = (
    "motion_direction",
    "gravity_compensation",
    "velocity_feedforward",
    "friction_feedforward",
    "K_zi",
)


def check_workspace(system: CooperativeSystem, trajectory: QuinticTrajectory, q) -> None:
    """Raise if the hands would leave their arms' reach along ``trajectory``.

    The reach of an arm is the sum of the distances between successive joint
    origins from its base to its hand at ``q``; the hands are carried rigidly
    with the object. Raises :class:`InvalidInputError` naming the trajectory.
    """
    model = system.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    state = SystemState(system, q)
    p_obj = workspace_position(state).z[:3]
    samples = trajectory.samples()
    for i, arm in enumerate(system.arms):
        chain = []
        j = arm.hand_joint
        while j > 0:
            chain.append(data.oMi[j].translation)
            j = model.parents[j]
        hand = data.oMf[arm.hand_frame].translation
        pts = [hand, *chain]
        reach = sum(np.linalg.norm(a - b) for a, b in itertools.pairwise(pts))
        base = chain[-1]
        offset = hand - p_obj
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


def run_experiment(
    system: CooperativeSystem | None = None,
    law: str = "paper",
    experiment: Experiment | None = None,
    servo: VelocityServo | None = None,
    progress: bool = False,
    plant: str = "nonlinear",
    kernel: bool | str | None = None,
    controller=None,
) -> ExperimentResult:
    """Run the section-6 experiment.

    Args:
        system: The cooperative system (default: the ADAM pair).
        law: ``"paper"`` or ``"integral"`` (see :mod:`flexarm.control.hybrid`).
        experiment: Scenario parameters.
        servo: Velocity servos (default: ADAM's); their armature must match the
            system's ``model.armature``.
        progress: Show a tqdm progress bar.
        plant: ``"nonlinear"`` (closed-chain dynamics, semi-implicit Euler) or
            ``"linear"`` (the ZOH model of eq. 34, :mod:`flexarm.control.linear_plant`).
        kernel: ``"python"``, ``"compiled"`` or ``"auto"`` (default: the
            ``FLEXARM_KERNEL`` variable, else ``"auto"``): run the physics, the
            wrist-sensor solve and the task vectors on
            :class:`flexarm.kernel.StepKernel` (same scheme, same results to
            rounding) or on the Python path (the nonlinear plant only).
        controller: The control law, replacing the hybrid law ``law`` names:
            a law object (:mod:`flexarm.control.law`), a factory
            ``f(system, servo_gain, experiment, law)`` returning one, or the name
            of a built-in (:data:`flexarm.control.controllers.CONTROLLERS`);
            ``None``: the hybrid law ``law`` (eqs. 27-29). Nonlinear rigid plant only.

    A system built with ``grasp="compliant"`` runs
    :func:`flexarm.control.compliant.run_compliant_experiment` (defaults) and
    returns its ``CompliantExperimentResult``.

    Raises:
        InvalidInputError: servo of the wrong size or whose armature
            :math:`G_r^2 J_m` differs from the system's.
    """
    if plant not in PLANTS:
        raise InvalidInputError("plant", plant, f"one of {PLANTS}")
    if system is None:
        from flexarm.adam.system import adam_system

        system = adam_system()
    exp = experiment or Experiment()
    if controller is not None and (
        plant != "nonlinear" or getattr(system, "grasp", "rigid") == "compliant"
    ):
        raise InvalidInputError(
            "controller", controller, "None (the hybrid law) on the linear or compliant plant"
        )
    if getattr(system, "grasp", "rigid") == "compliant":
        if plant != "nonlinear":
            raise InvalidInputError("plant", plant, "'nonlinear' with a compliant grasp")
        from .compliant import run_compliant_experiment

        return run_compliant_experiment(system, law, exp, servo, progress=progress)
    if plant == "linear":
        from .linear_plant import run_linear_experiment

        plain = Experiment()
        odd = [n for n in _GENERIC_FIELDS if np.any(getattr(exp, n) != getattr(plain, n))]
        odd += [n for n in ("internal_force", "internal_moment") if np.ndim(getattr(exp, n))]
        if odd:  # the linear plant implements the paper's scenario only
            raise InvalidInputError("plant", plant, f"'nonlinear' with {', '.join(odd)}")

        return run_linear_experiment(system, law, exp, servo)
    n_sub = exp.steps_per_sample()
    servo = servo or VelocityServo.adam()
    servo.check_system(system)
    gain = servo.gain
    if controller is None:
        ctrl = exp.controller(system, gain, law)
    else:
        from .controllers import make_controller

        ctrl = make_controller(controller, system, gain, exp, law)
        law = getattr(ctrl, "name", None) or (
            controller if isinstance(controller, str) else type(ctrl).__name__
        )
    direction = np.asarray(exp.motion_direction, dtype=float)
    if direction.shape != (3,) or not np.isfinite(direction).all() or not direction.any():
        raise InvalidInputError("motion_direction", exp.motion_direction, "a non-zero 3-vector")
    direction = direction / np.linalg.norm(direction)
    q0 = closed_chain_equilibrium(system).q
    state = SystemState(system, q0)
    wp0 = workspace_position(state)
    R0 = wp0.rotation_absolute
    p0 = wp0.z[:3]
    rotvec0 = wp0.z[3:6]
    traj = QuinticTrajectory(
        p0, p0 + exp.motion_distance * (R0 @ direction), 0.0, exp.motion_duration
    )
    check_workspace(system, traj, q0)
    compiled = use_kernel(kernel, system)
    integ = SemiImplicitEuler(system, exp.physics_step, beta=exp.baumgarte_beta)
    n_samples = round(exp.duration / exp.control_period) + 1
    h_d = np.zeros(12)
    h_d[6:] = exp.internal_wrench()
    desired = desired_task(traj, rotvec0, h_d, n_samples, exp.control_period)
    log = run_samples(
        system,
        ctrl,
        desired,
        q0,
        gain,
        integ,
        n_sub,
        compiled,
        progress_label=f"reproduce [{law}]" if progress else None,
    )
    law_log = ctrl.log() if callable(getattr(ctrl, "log", None)) else None
    return _result(system, law, desired, log, R0, law_log)


def _result(system, law, desired, log, R0, law_log=None) -> ExperimentResult:
    """The :class:`ExperimentResult` of a run from its record (all samples at once)."""
    fm = system.fmodel
    Ra = log.rotation_absolute
    report = report_columns(system, desired.t, log.z, log.h, Ra, log.q, R0)
    f_r_object = np.concatenate(
        [np.einsum("nji,nj->ni", Ra, log.f_r[:, :3]), np.einsum("nji,nj->ni", Ra, log.f_r[:, 3:])],
        axis=1,
    )
    references = reference_columns(desired.z[:, :3], desired.h, R0)
    theta_q = _theta_q_indices(system)
    if theta_q is None:
        theta = np.array([joint_angles(system, q) for q in log.q])
    else:
        theta = log.q[:, theta_q]
    return ExperimentResult(
        law,
        desired.t,
        log.z,
        log.h,
        f_r_object,
        log.q[:, fm.e_idx_q] - fm.e_rest,
        report,
        log.closure,
        references,
        log.command,
        theta,
        log.theta_dot,
        _theta_names(system),
        np.asarray(limit_violations(system.model, log.q, fm.theta_idx_v), dtype=int),
        log.q,
        desired.z[:, :3].copy(),
        law_log,
        log.torque,
    )


def _theta_q_indices(system: CooperativeSystem) -> np.ndarray | None:
    """Indices in ``q`` of the actuated joints if each has one coordinate (else ``None``).

    Then ``q[idx]`` is :func:`~flexarm.control.posture.joint_angles` without its
    per-call joint lookup (the scenario's loop records it at every sample).
    """
    model = system.model
    idx = []
    for iv in system.fmodel.theta_idx_v:
        j = next(j for j in range(1, model.njoints) if model.joints[j].idx_v == int(iv))
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            return None
        idx.append(model.joints[j].idx_q)
    return np.array(idx, dtype=int)


def _theta_names(system: CooperativeSystem) -> tuple[str, ...]:
    model = system.model
    names = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        for k in range(jm.idx_v, jm.idx_v + jm.nv):
            names[k] = model.names[j]
    return tuple(names[int(k)] for k in system.fmodel.theta_idx_v)
