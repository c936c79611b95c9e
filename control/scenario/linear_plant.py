"""A discrete linear plant (eq. 34) and the section-6 experiment on it.

As the paper's MATLAB simulation did (section 5.4), the law runs on the linear
model sampled with a zero-order hold,

.. math::

    x(k+1) = \\Phi x(k) + \\Gamma\\,(\\dot\\theta_c(k) - \\dot\\theta_{c0})
    + \\Gamma_\\tau\\,\\tau(k),
    \\qquad x = [\\dot\\xi; \\xi], \\qquad \\delta q = N\\xi,

in the minimal coordinates of :mod:`flexarm.linearize`. A joint torque the law
adds to the servo's (gravity compensation :math:`g_\\theta(q)` evaluated at the
reconstructed configuration, the friction and inertia feed-forward) enters
through the linearisation's generalised-force input :math:`w = L\\tau`, held over
the period like the command: :math:`\\Gamma_\\tau` is the zero-order hold of
:math:`(A, E L)`. The law reads the same sensors as on the nonlinear plant: the
posture :math:`q = q_0 \\oplus N\\xi` (forward kinematics) and the wrist-sensor
wrenches of the linear output map
:math:`f_h = f_{h0} + H_x x + H_u(\\dot\\theta_c - \\dot\\theta_{c0}) + H_\\tau\\tau`,
with the command and torque held since the previous sample.

**The operating point is the run's start**, the closed loop's own rest with
its law: :class:`LinearSamplePlant` runs the rest start of
:mod:`flexarm.control.scenario.rest` on the nonlinear plant (the same as the
nonlinear run's; compiled or Python path by ``kernel=``), then linearises at the
rest it reached: :func:`~flexarm.operating_point.rest_operating_point` with
the joints held at the settled angles, the holding torques
:math:`\\tau_0 = \\Lambda\\dot\\theta_{c0}` the law and its torques supply there. A
start already at rest (ADAM's) is linearised at the joint-held statics of
``system.q0``, as the paper's scenario always was. Every law runs on it
(``controller=`` included), with every task option (``motion_direction``,
three-component internal wrenches, ``K_zi``, the feed-forwards).

**Refused, with the physical reason** (:func:`check_linear_plant`): a pair whose
URDF joints have Coulomb friction :math:`F_c\\tanh(\\dot\\theta/v_b)` (its slope at
rest, :math:`F_c/v_b`, holds only for :math:`|\\dot\\theta| \\ll v_b`; beyond the band
it is a constant torque whose sign follows the motion), and the compliant grasp
(unilateral patches, friction that sticks or slides).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import add_torques, measure_task, task_jacobian
from flexarm.control.scenario.plants import KernelPlant, PlantSample, PythonPlant
from flexarm.control.scenario.sample_log import SampleLog
from flexarm.cooperative import CooperativeSystem
from flexarm.discretize import DiscreteModel, zoh
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector
from flexarm.linearize import Linearization, linearize, rest_operating_point
from flexarm.state import SystemState

__all__ = ["LinearPlant", "LinearSamplePlant", "check_linear_plant", "linear_plant"]


class LinearPlant:
    """The closed chain's minimal linear model, sampled with a zero-order hold.

    Args:
        system: The cooperative system.
        linearization: Its linearisation (:func:`flexarm.linearize.linearize`).
        sample_time: Sample time :math:`T` [s].

    Attributes:
        discrete: :math:`\\Phi, \\Gamma` (:class:`~flexarm.discretize.DiscreteModel`).
        x: Current state :math:`[\\dot\\xi; \\xi]`.
    """

    def __init__(self, system: CooperativeSystem, linearization: Linearization, sample_time):
        if not isinstance(linearization, Linearization):
            raise InvalidInputError("linearization", linearization, "a Linearization")
        self.system = system
        self.linearization = linearization
        m = linearization.minimal
        self.discrete: DiscreteModel = zoh(m.A, m.B, sample_time)
        self.sample_time = self.discrete.sample_time
        self._n = m.n
        self._N = linearization.coordinates.basis
        self._q0 = linearization.point.q
        self._u0 = linearization.point.velocity_command
        self._Phi = self.discrete.Phi
        self._Gamma = self.discrete.Gamma
        self._offset = self._Gamma @ self._u0
        self._H_x, self._H_u = linearization.minimal_outputs()
        self._f_h0 = linearization.hand_wrenches.reshape(12)
        nv, n = self._N.shape
        T = np.zeros((2 * nv, 2 * n))
        T[:nv, :n] = self._N
        T[nv:, n:] = self._N
        self._F_x = linearization.f_r_state @ T
        self._F_u = linearization.f_r_input
        self._Gamma_tau = None
        self.x = np.zeros(2 * n)

    @property
    def torque_input(self) -> np.ndarray:
        """:math:`\\Gamma_\\tau`: the zero-order hold of :math:`(A, E L)`, ``(2n, n_theta)``.

        A joint torque held over the sample [N m] is the generalised force
        :math:`w = L\\tau` of :mod:`flexarm.linearize` (formed once, when first used).
        """
        if self._Gamma_tau is None:
            m = self.linearization.minimal
            self._Gamma_tau = zoh(m.A, m.E @ self.system.fmodel.L, self.sample_time).Gamma
        return self._Gamma_tau

    def reset(self, x=None) -> None:
        """Back to the operating point, or to state ``x``."""
        self.x = np.zeros(2 * self._n) if x is None else as_finite_vector("x", x, 2 * self._n)

    def step(self, velocity_command, torque=None) -> np.ndarray:
        """Advance one sample with the command [rad/s] and a joint torque [N m] held (no checks)."""
        self.x = self._Phi @ self.x + self._Gamma @ velocity_command - self._offset
        if torque is not None:
            self.x = self.x + self.torque_input @ torque
        return self.x

    def configuration(self) -> tuple[np.ndarray, np.ndarray]:
        """:math:`(q_0 \\oplus N\\xi,\\; N\\dot\\xi)` of the current state."""
        n = self._n
        q = pin.integrate(self.system.model, self._q0, self._N @ self.x[n:])
        return q, self._N @ self.x[:n]

    def hand_wrenches(self, held_command, held_torque=None) -> np.ndarray:
        """Wrist-sensor wrenches ``(2, 6)`` [N, N m] with the command [rad/s] and torque [N m] held."""
        du = held_command - self._u0
        f_h = self._f_h0 + self._H_x @ self.x + self._H_u @ du
        if held_torque is not None:
            f_h = f_h + self.linearization.hand_torque @ held_torque
        return f_h.reshape(2, 6)

    def internal_force(self, held_command, held_torque=None) -> np.ndarray:
        """Internal force of the selected directions, world-aligned [N, N m] (eq. 22, linear)."""
        du = held_command - self._u0
        f_r = self.linearization.point.f_r + self._F_x @ self.x + self._F_u @ du
        if held_torque is not None:
            f_r = f_r + self.linearization.f_r_torque @ held_torque
        return f_r


def check_linear_plant(system: CooperativeSystem) -> None:
    """Refuse a pair the linear plant cannot model honestly (see the module docstring).

    Raises:
        InvalidInputError: field ``plant``, naming the joint with Coulomb friction.
    """
    jd = system.fmodel.joint_dynamics
    if jd is None or not np.any(jd.friction > 0):
        return
    j = int(np.argmax(jd.friction))
    raise InvalidInputError(
        "plant",
        "linear",
        "'nonlinear' or 'compliant' for a pair whose joints have Coulomb friction",
        f"joint {jd.joint_names[j]!r} has F_c = {jd.friction[j]:g} N m: F_c tanh(dtheta/v_b) is "
        f"linear only for |dtheta| << v_b = {jd.velocity_band:g} rad/s (slope "
        f"{jd.friction[j] / jd.velocity_band:g} N m s/rad at rest); beyond the band it is a "
        "constant torque whose sign follows the motion",
    )


def linear_plant(compiled: bool, sample_time: float):
    """The sample loop's ``plant=`` factory of a linear run (its rest start on ``compiled``'s path)."""

    def make(ctx, q0, integrator, n_sub, n_rows):
        return LinearSamplePlant(ctx, q0, integrator, n_sub, compiled, sample_time)

    return make


class LinearSamplePlant:
    """:class:`LinearPlant` in the sample loop (the contract of :mod:`flexarm.control.scenario.plants`).

    Args:
        ctx: The loop's context (law, desired task, servo gain).
        q0: The start [rad, m].
        integrator: The nonlinear plant's step, for the rest start.
        n_sub: Physics steps per control period of the rest start.
        compiled: Settle on the compiled kernel (else Python).
        sample_time: The control period :math:`T` [s] (one linear step per sample).

    Attributes:
        model: The :class:`LinearPlant` (``None`` until :meth:`start`).
    """

    _FIELDS = ("z", "h", "rotation_object_to_world", "f_r", "q", "theta_dot", "closure")

    def __init__(self, ctx, q0, integrator, n_sub, compiled, sample_time):
        self.ctx = ctx
        self.rigid = (KernelPlant if compiled else PythonPlant)(ctx, q0, integrator, n_sub, 1)
        self.sample_time = sample_time
        self.model = None
        self.state = SystemState(ctx.system, q0)
        self.theta = ctx.system.fmodel.theta_idx_v
        self.rows = {k: [] for k in self._FIELDS}

    def velocity(self) -> np.ndarray:
        """The current generalised velocity [rad/s, m/s] (the nonlinear plant's before :meth:`start`)."""
        return self.rigid.velocity() if self.model is None else self.model.configuration()[1]

    def start(self, ctx, command, ff, tau_period, first):
        """Linearise at the rest the loop reached (joints held there), or at ``system.q0``'s statics."""
        system, gain = ctx.system, ctx.gain
        if first:  # settled before t = 0: the rest start's state
            q = self.rigid.kern.q if isinstance(self.rigid, KernelPlant) else self.rigid.state.q
            point = rest_operating_point(system, gain, q=np.array(q))
        else:  # the start was at rest: the joint-held statics (the run's q0)
            point = rest_operating_point(system, gain)
        self.model = LinearPlant(system, linearize(system, point), self.sample_time)
        self.state = SystemState(system, point.q)
        return command, ff, tau_period, first

    def sample(self, k, n, command, tau_period, ff) -> PlantSample:
        """One linear step if ``n`` (a control period), then sample ``k`` of the sensors' outputs."""
        if self.model is None:  # settling before t = 0, on the nonlinear plant
            return self.rigid.sample(k, n, command, tau_period, ff)
        model, state = self.model, self.state
        if n:
            model.step(command, tau_period)
        q, v = model.configuration()
        state.update(q, v, check=False)
        pre = self.ctx.pre_torque(state)
        torque = add_torques(pre, ff)  # what the servo adds over the held command
        f_h = model.hand_wrenches(command, torque)
        meas = measure_task(state, f_h)
        J = task_jacobian(state, meas.rotation_object_to_world)
        svd = np.linalg.svd(J, full_matrices=False)  # once, for the law
        theta_dot = v[self.theta]
        if k >= 0:
            f_r = np.zeros(6)
            f_r[self.ctx.system.constrained_idx] = model.internal_force(command, torque)
            closure = float(np.max(np.abs(state.closure_error())))
            values = (meas.z, meas.h, meas.rotation_object_to_world, f_r, q, theta_dot, closure)
            for name, value in zip(self._FIELDS, values, strict=True):
                self.rows[name].append(value)
        return PlantSample(meas, J, q, theta_dot, state, f_h, svd, pre)

    def log(self, commands, torques, rest) -> SampleLog:
        """The run's record (``closure``: the reconstructed posture's, second order in the motion)."""
        arrays = (np.array(self.rows[name]) for name in self._FIELDS)
        return SampleLog(*arrays, commands, torques, rest)
