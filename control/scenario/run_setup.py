"""What a run shares on every plant: the law, the start, the plan and the desired task.

:func:`prepare_run` is done once per :func:`~flexarm.control.scenario.run.run_experiment`,
whatever the plant (the closed chain on either path, the compliant grasp, the
linear ZOH model): the servo checked against the system, the law built
(the hybrid law ``law`` names, or ``controller=``), the start
:math:`q_0` (:func:`flexarm.statics.closed_chain_equilibrium`: gravity with the
joints held), the object's initial frame :math:`R_a(0)` (as the law measures it:
at the measured configuration of :math:`q_0` when flexible joints are unmeasured,
:mod:`flexarm.measurement`), the quintic along
``motion_direction`` checked against the arms' reach, the integrator, and the
desired task vectors of every sample
(:func:`~flexarm.control.scenario.sample_loop.desired_task`). The plants then
differ only in what one sample does (:mod:`flexarm.control.scenario.plants`).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from flexarm.control.scenario.experiment import Experiment, check_workspace
from flexarm.control.scenario.sample_loop import DesiredTask, desired_task
from flexarm.control.scenario.servo import VelocityServo
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.cooperative import CooperativeSystem
from flexarm.input_checks import check_positive
from flexarm.integrator import SemiImplicitEuler
from flexarm.measurement import Measurement
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium
from flexarm.step_springs import spring_treatment
from flexarm.system_cache import system_memo
from flexarm.workspace import workspace_position

__all__ = ["RigidStep", "RunSetup", "prepare_run"]


class RigidStep:
    """The rigid plant's semi-implicit step: its settings, its integrator built on first use.

    The kernel's plant reads the settings only (it steps in C++); a Python plant's
    :meth:`step` builds the :class:`~flexarm.integrator.SemiImplicitEuler` (the springs
    treated as the model asks) once, then steps it.

    Args:
        system: The cooperative system.
        dt: Physics step [s].
        beta: Loop-closure gain [-].

    Raises:
        InvalidInputError: a step that is not positive or a negative ``beta``.
    """

    def __init__(self, system: CooperativeSystem, dt: float, beta: float):
        self.system = system
        self.dt = check_positive("dt", dt)
        self.beta = check_positive("beta", beta, allow_zero=True)
        self.implicit_springs, self.omega_max = spring_treatment(system, self.dt, None)
        self._integrator = None

    @property
    def integrator(self) -> SemiImplicitEuler:
        """The :class:`~flexarm.integrator.SemiImplicitEuler` of these settings (made once)."""
        if self._integrator is None:
            self._integrator = SemiImplicitEuler(self.system, self.dt, beta=self.beta)
        return self._integrator

    def step(self, *args, **kwargs):
        """:meth:`SemiImplicitEuler.step <flexarm.integrator.SemiImplicitEuler.step>`."""
        return self.integrator.step(*args, **kwargs)

    def advance(self, *args, **kwargs):
        """:meth:`SemiImplicitEuler.advance <flexarm.integrator.SemiImplicitEuler.advance>`."""
        return self.integrator.advance(*args, **kwargs)


class RunSetup(NamedTuple):
    """The parts of a run every plant shares (see the module docstring).

    Attributes:
        law: The control law (:mod:`flexarm.control.laws.interface`).
        name: The run's name: ``law``, or the name of the ``controller=`` law.
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        q0: The start, joints held under gravity [rad, m].
        rotation_initial: :math:`R_a(0)`, the object's initial rotation (object to world).
        desired: The desired task vectors of every sample.
        integrator: The rigid plant's physics step (:class:`RigidStep`: its settings, and
            its :class:`~flexarm.integrator.SemiImplicitEuler` once a Python plant steps).
        n_sub: Physics steps per control period.
        rest_periods: Most control periods settled before ``t = 0`` (0: no rest start).
        rest_tolerance: Settled when every velocity is below it [rad/s, m/s].
    """

    law: object
    name: str
    servo_gain: np.ndarray
    q0: np.ndarray
    rotation_initial: np.ndarray
    desired: DesiredTask
    integrator: RigidStep
    n_sub: int
    rest_periods: int
    rest_tolerance: float


def prepare_run(
    system: CooperativeSystem,
    law: str,
    exp: Experiment,
    servo: VelocityServo | None = None,
    controller=None,
) -> RunSetup:
    """The shared set-up of a run (arguments of :func:`~flexarm.control.scenario.run.run_experiment`).

    Raises:
        InvalidInputError: a servo of the wrong size or whose armature
            :math:`G_r^2 J_m` differs from the system's; a bad ``controller``;
            a motion leaving an arm's reach.
    """
    n_sub = exp.steps_per_sample()
    gain = _servo_gain(system, servo)
    ctrl, name = _law(system, gain, exp, law, controller)
    direction = np.asarray(exp.motion_direction, dtype=float)  # checked by Experiment
    direction = direction / np.linalg.norm(direction)  # the default (0, 1, 0): R_a(0)'s y axis
    q0 = closed_chain_equilibrium(system).q
    R0, p0, rotvec0 = _object_pose(system, q0)
    traj = QuinticTrajectory(
        p0, p0 + exp.motion_distance * (R0 @ direction), 0.0, exp.motion_duration
    )
    check_workspace(system, traj, q0)
    integ = RigidStep(system, exp.physics_step, exp.baumgarte_beta)
    n_samples = round(exp.duration / exp.control_period) + 1
    h_d = np.zeros(12)
    h_d[6:] = exp.internal_wrench()  # a number each, or three components
    desired = desired_task(traj, rotvec0, h_d, n_samples, exp.control_period)
    rest_periods = round(exp.rest_time / exp.control_period) if exp.rest_start else 0
    return RunSetup(
        ctrl, name, gain, q0, R0, desired, integ, n_sub, rest_periods, exp.rest_tolerance
    )


def _servo_gain(system, servo: VelocityServo | None) -> np.ndarray:
    """:math:`\\Lambda` of ``servo`` (``None``: ADAM's), the servo checked against ``system``.

    ADAM's servos are made once, and checked once per system
    (:func:`flexarm.system_cache.system_memo`); the caller gets its own gain.
    """
    if servo is not None:
        servo.check_system(system)
        return servo.gain
    adam = _adam_servo()
    key = ("adam_servo_checked", system.model.armature.tobytes())
    return system_memo(system, key, lambda: _checked_gain(adam, system)).copy()


@functools.cache
def _adam_servo() -> VelocityServo:
    return VelocityServo.adam()


def _checked_gain(servo: VelocityServo, system) -> np.ndarray:
    servo.check_system(system)
    gain = servo.gain
    gain.flags.writeable = False
    return gain


def _object_pose(system, q0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:math:`R_a(0)`, the object's position [m] and rotation vector [rad] as the law sees ``q0``.

    At the measured configuration of ``q0`` when flexible joints are unmeasured
    (:mod:`flexarm.measurement`); once per system and ``q0``, copies returned.
    """

    def pose():
        measurement = Measurement(system)  # the plan starts where the law measures the object
        q_seen = measurement.configuration(q0) if measurement.active else q0
        wp0 = workspace_position(SystemState(system, q_seen))
        out = (wp0.rotation_object_to_world, wp0.z[:3], wp0.z[3:6])
        for arr in out:
            arr.flags.writeable = False
        return out

    held = system_memo(system, ("object_pose", np.asarray(q0).tobytes()), pose)
    return tuple(arr.copy() for arr in held)


def _law(system, gain, exp: Experiment, law: str, controller) -> tuple[object, str]:
    """The run's law and its name: the hybrid law ``law``, or ``controller=``'s."""
    if controller is None:
        return exp.controller(system, gain, law), law
    from flexarm.control.laws.registry import make_controller

    ctrl = make_controller(controller, system, gain, exp, law)
    name = getattr(ctrl, "name", None) or (
        controller if isinstance(controller, str) else type(ctrl).__name__
    )
    return ctrl, name
