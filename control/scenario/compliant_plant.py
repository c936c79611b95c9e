"""The compliant grasp as a plant of the scenario's sample loop.

:class:`CompliantPlant` keeps the contract of :mod:`flexarm.control.scenario.plants`.
Before ``t = 0`` it is a :class:`~flexarm.control.scenario.plants.PythonPlant`
of the rigid weld: the rest start settles on it, then :meth:`CompliantPlant.start`
squeezes the box on it for the pre-roll (the law's targets: the initial pose
and the run's internal wrench, no motion) and switches to the compliant grasp
(:func:`~flexarm.contact.integrator.held_state`), the last pre-roll command's
period advanced on the weld first. From ``t = 0`` each sample advances
:class:`~flexarm.contact.integrator.CompliantEuler` with the servo command and
the held torque (gravity compensation, feed-forward), updates a rigid
:class:`~flexarm.state.SystemState` with the arms' part of the state (the law's
kinematics) and reads the wrist sensors from the patch wrenches. The run ends
at the first sample with a hand off its face (``ended``). Its record
(:class:`CompliantLog`) adds the contact columns and the box's pose.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from flexarm.contact import CompliantEuler, CompliantSystem, held_state
from flexarm.control.laws.interface import add_torques, measure_task, task_jacobian
from flexarm.control.scenario.plants import PlantSample, PythonPlant
from flexarm.control.scenario.sample_log import SampleLog

__all__ = ["CompliantLog", "CompliantPlant", "compliant_plant"]

_FIELDS = ("z", "h", "rotation_object_to_world", "f_r", "q", "theta_dot", "closure")
_EXTRA = ("contact", "object_position", "object_rotation")
#: The contact columns of a sample on the weld: no slip, no normal force read, stuck, held.
_WELD_ROW = (0.0, 0.0, np.nan, np.nan, 1.0, 1.0, 1.0)


class CompliantLog(NamedTuple):
    """The record of a compliant run.

    Attributes:
        samples: The task record every plant keeps (:class:`SampleLog`).
        contact: The contact columns per sample ``(n, 7)``
            (:data:`~flexarm.control.scenario.compliant.COMPLIANT_COLUMNS`).
        object_position: The box's centre, world frame ``(n, 3)`` [m].
        object_rotation: Its rotation vector, world frame ``(n, 3)`` [rad].
    """

    samples: SampleLog
    contact: np.ndarray
    object_position: np.ndarray
    object_rotation: np.ndarray


def compliant_plant(csystem: CompliantSystem | None, pre_roll_periods: int):
    """The sample loop's ``plant=`` factory of a compliant run (``None``: the welded reference)."""

    def make(ctx, q0, integrator, n_sub, n_rows):
        return CompliantPlant(ctx, q0, integrator, n_sub, n_rows, csystem, pre_roll_periods)

    return make


class CompliantPlant:
    """The compliant grasp, one control sample at a time (see the module docstring).

    Args:
        ctx: The loop's context (law, desired task, servo gain).
        q0: Start configuration of the rigid weld [rad, m].
        integrator: The rigid weld's step (its ``dt`` is the compliant step's too).
        n_sub: Physics steps per control period.
        n_rows: Samples of the run.
        csystem: The compliant system (``None``: stay on the weld, the reference).
        pre_roll_periods: Control periods of the squeeze before ``t = 0``.

    Attributes:
        ended: A hand slid off its face at the last sample: the object is lost.
    """

    def __init__(self, ctx, q0, integrator, n_sub, n_rows, csystem, pre_roll_periods):
        self.ctx = ctx
        self.rigid = PythonPlant(ctx, q0, integrator, n_sub, n_rows)
        self.n_sub = n_sub
        self.csystem = csystem
        self.pre_roll_periods = int(pre_roll_periods)
        self.cstate = None
        self.ended = False
        self.theta = ctx.system.fmodel.theta_idx_v
        self.rows = {k: [] for k in _FIELDS}
        self.extra = {k: [] for k in _EXTRA}
        if csystem is not None:
            self.cinteg = CompliantEuler(csystem, integrator.dt)

    def velocity(self) -> np.ndarray:
        """The current generalised velocity [rad/s, m/s] (the weld's before the switch)."""
        return self.rigid.velocity() if self.cstate is None else self.cstate.v.copy()

    def start(self, ctx, command, ff, tau_period, first):
        """The held start: squeeze on the weld for the pre-roll, then switch (module docstring)."""
        desired = ctx.desired
        ctx.rest_targets = (desired.z[0].copy(), desired.h)  # hold the pose, squeeze
        n = first
        for _ in range(self.pre_roll_periods):
            s = self.rigid.sample(-1, n, command, tau_period, ff)
            command, ff = ctx.command(-1, s)
            tau_period = add_torques(s.pre, ff)
            n = self.n_sub
        if self.csystem is None:  # the weld: its next sample advances the held period
            return command, ff, tau_period, n
        s = self.rigid.sample(
            -1, n, command, tau_period, ff
        )  # the period, then the hands' wrenches
        self.cstate = held_state(self.csystem, self.rigid.state, s.f_h)
        self._d0 = self.cstate.d.copy()
        return command, ff, tau_period, 0

    def sample(self, k, n, command, tau_period, ff) -> PlantSample:
        """Advance ``n`` steps with the command and torque held, then take sample ``k``."""
        if self.cstate is None:  # before the switch, or the welded reference
            s = self.rigid.sample(k, n, command, tau_period, ff)
            if k >= 0:
                self._record_extra(_WELD_ROW, self.rigid.state.transform_object_to_world[0])
            return s
        cstate, ctx = self.cstate, self.ctx
        for _ in range(n):
            self.cinteg.step(cstate, tau_period, servo_gain=ctx.gain, velocity_command=command)
        rigid = self.rigid.state
        cs = self.csystem
        rigid.update(cstate.q[: cs.n_arm_q], cstate.v[: cs.n_arm_v], check=False)
        cf = cstate.contact_forces()
        pre = ctx.pre_torque(rigid)
        meas = measure_task(rigid, cf.f_h)
        J = task_jacobian(rigid, meas.rotation_object_to_world)
        svd = np.linalg.svd(J, full_matrices=False)  # once, for the law
        theta_dot = rigid.v[self.theta]
        if k >= 0:
            self._record(meas, rigid, theta_dot, cf)
        self.ended = not cstate.on_face.all()
        return PlantSample(meas, J, rigid.q, theta_dot, rigid, cf.f_h, svd, pre)

    def _record(self, meas, rigid, theta_dot, cf) -> None:
        """One compliant sample's rows: the task record, the contact columns, the box's pose."""
        R_a, h = meas.rotation_object_to_world, meas.h
        f_r = np.concatenate([R_a @ h[6:9], R_a @ h[9:12]])  # the sensors' internal wrench, world
        closure = float(np.max(np.abs(rigid.closure_error())))
        values = (meas.z, h, R_a, f_r, rigid.q.copy(), theta_dot, closure)
        for name, value in zip(_FIELDS, values, strict=True):
            self.rows[name].append(value)
        cstate = self.cstate
        slip = np.linalg.norm(cstate.d[:, 1:3] - self._d0[:, 1:3], axis=1)
        held = float(cstate.on_face.all())
        row = (*slip, *cf.normal_force, *cf.stick.astype(float), held)
        self._record_extra(row, cstate.transform_object_to_world)

    def _record_extra(self, contact_row, transform_object_to_world) -> None:
        self.extra["contact"].append(list(contact_row))
        self.extra["object_position"].append(transform_object_to_world.translation.copy())
        self.extra["object_rotation"].append(pin.log3(transform_object_to_world.rotation))

    def log(self, commands, torques, rest) -> CompliantLog:
        """The run's record, with the contact columns and the box's pose."""
        if self.cstate is None:
            log = self.rigid.log(commands, torques, rest)
        else:
            arrays = (np.array(self.rows[name]) for name in _FIELDS)
            log = SampleLog(*arrays, commands, torques, rest)
        return CompliantLog(log, *(np.array(self.extra[k]) for k in _EXTRA))
