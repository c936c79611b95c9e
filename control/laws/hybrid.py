"""Symmetric hybrid position/force control (paper eqs. 26-30; Uchiyama & Dauchez).

Task vectors (eq. 26), with the duality-consistent workspace vectors of
:mod:`flexarm.workspace`:

.. math::

    h = [{}^0f_a;\\; {}^af_r], \\qquad z = [{}^0p_a;\\; {}^ap_r]

i.e. the external part in the world frame :math:`\\Sigma_0` and the internal part
in the object frame :math:`\\Sigma_a` (rotated by :math:`R_a^T`). The joint
velocity command is (eqs. 27-29)

.. math::

    \\dot\\theta_c = \\underbrace{J_{D\\theta}^{+} S K_{zp} (z_d - z)}_{\\dot\\theta_z}
    + \\underbrace{\\Lambda^{-1} J_{D\\theta}^T (I - S)\\,[K_{hp}(h_d - h) + K_i\\,\\xi]}_{\\dot\\theta_h},
    \\qquad \\xi_{k+1} = \\xi_k + T_s (I - S)(h_d - h)

with :math:`J_{D\\theta} = H U^T \\mathrm{diag}(J_{b1\\theta}, J_{b2\\theta})` (eq. 30).
Orientation errors are rotation vectors (:math:`\\log(R_d R_a^T)`), so
:math:`B_a = I`.

**Laws.** ``law="paper"`` is eq. (29) exactly (:math:`K_i = 0`). At rest the
servo (eq. 24) needs a velocity error to hold a torque, so in each
force-controlled direction :math:`h = K_{hp}/(1 + K_{hp})\\,h_d`: with
:math:`K_{hp} = 0.4` only 29 % of the target. ``law="integral"`` adds the
integral term :math:`K_i\\xi`, which removes that steady-state error; the sampled
force loop has a pole at :math:`z = -K_{hp}` and integral action is stable for
:math:`K_i < 2(1 - K_{hp})/T_s` (80 1/s for the paper's values; flexarm's ADAM
default 16 1/s leaves a wide margin). The integral runs only in the task
directions the joints can act on (non-zero rows of :math:`J_{D\\theta}` at
construction), so uncontrollable directions (e.g. out-of-plane internal forces
of a planar pair) cannot wind up.

**Terms.** Everything beyond eqs. (27)-(29) is a term of the ``terms`` list
(:mod:`flexarm.control.laws.terms`: task rates, joint rates, sample and
feed-forward torques, each summed in list order): the posture task of redundant
arms, velocity feed-forward, the :math:`K_{zi}` integral, gravity compensation,
friction and inertia feed-forward. ``terms=None`` is ``[PostureTerm()]``.

*Decision.* The constructor is the law's alone (gains, selection, period, law,
:math:`K_i`, singularity handling) plus ``terms``: the former switches
(``gravity_compensation``, ``K_zi``, ``posture_gain``, ...) are gone rather than
kept as a second way to say the same. An
:class:`~flexarm.control.scenario.experiment.Experiment`'s fields (a
configuration's ``[task]`` keys) still name them, and its ``controller`` turns
them into terms in the order that keeps every run bit for bit.

**Singularity.** :math:`J_{D\\theta}^{+}` is the pseudo-inverse truncated to the
rank :math:`J_{D\\theta}` has at construction. If its smallest retained singular
value falls below ``singular_threshold`` times the largest, :meth:`update`
raises :class:`~flexarm.exceptions.SingularityError`, unless ``damping`` > 0, in
which case the damped least-squares inverse
:math:`J^T(JJ^T + \\lambda^2 I)^{-1}` is used.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from flexarm.control.laws.base import Controller
from flexarm.control.laws.gains import LAWS, PositionIntegral, law_gains
from flexarm.control.laws.inertia_feedforward import InertiaFeedforward
from flexarm.control.laws.interface import (
    ControlSample,
    LawOutput,
    TaskMeasurement,
    measure_task,
    task_jacobian,
    trusted_output,
)
from flexarm.control.laws.posture import PostureTerm
from flexarm.control.laws.task_kinematics import jacobian_rank, rest_jacobian_rank
from flexarm.control.laws.terms import FeedforwardStep, LawSetup, TaskStep, TermList
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError, SingularityError
from flexarm.input_checks import as_finite_matrix, as_finite_vector, check_positive
from flexarm.state import SystemState

__all__ = ["LAWS", "ControlOutput", "SymmetricHybridController", "TaskMeasurement"]


class ControlOutput(NamedTuple):
    """Result of one controller update.

    Attributes:
        velocity_command: :math:`\\dot\\theta_c` [rad/s], ``(n_theta,)``.
        position_part: :math:`\\dot\\theta_z` [rad/s].
        force_part: :math:`\\dot\\theta_h` [rad/s].
        measurement: The task-space measurement used.
        z_error: :math:`z_d - z` (rotation-vector errors) [m, rad].
        h_error: :math:`h_d - h` [N, N m].
        posture_part: The sum of the joint-rate terms, the posture task's
            null-space rate :math:`\\dot\\theta_n` [rad/s] (``None`` without any;
            it is in ``velocity_command``).
        task_rate: :math:`S K_{zp} e_z` plus the task-rate terms (:math:`S\\dot z_d`,
            :math:`S K_{zi}\\zeta`), the task velocity the position part maps [m/s, rad/s].
        feedforward_torque: The feed-forward terms' torque over the next period
            ``(n_theta,)`` [N m] (``None`` without any).
    """

    velocity_command: np.ndarray
    position_part: np.ndarray
    force_part: np.ndarray
    measurement: TaskMeasurement
    z_error: np.ndarray
    h_error: np.ndarray
    posture_part: np.ndarray | None = None
    task_rate: np.ndarray | None = None
    feedforward_torque: np.ndarray | None = None


class SymmetricHybridController(Controller):
    """Symmetric hybrid position/force controller for any cooperative system.

    Args:
        system: The cooperative system.
        servo_gain: :math:`\\Lambda` per joint ``(n_theta,)`` [N m s/rad].
        selection: Diagonal of :math:`S` (1 = position-controlled, 0 =
            force-controlled), 12 entries ordered as :math:`z`.
        K_zp: Position gain [1/s] (scalar, 12-vector or diagonal matrix).
        K_hp: Force gain [-] (same forms).
        control_period: Sample time :math:`T_s` [s].
        law: ``"paper"`` (eq. 29) or ``"integral"``.
        K_i: Integral gain [1/s] of the ``"integral"`` law.
        singular_threshold: Relative singular-value threshold of :math:`J_{D\\theta}`.
        damping: Damped least-squares factor :math:`\\lambda`; 0 raises on singularity.
        terms: The law's :class:`~flexarm.control.laws.terms.Term` objects, summed in
            list order (module docstring); ``None``: ``[PostureTerm()]``.
    """

    def __init__(
        self,
        system: CooperativeSystem,
        servo_gain,
        selection,
        K_zp,
        K_hp,
        control_period: float,
        law: str = "paper",
        K_i=0.0,
        singular_threshold: float = 1e-3,
        damping: float = 0.0,
        terms=None,
    ):
        self.system = system
        n = system.fmodel.n_theta
        self.servo_gain, self.selection, self.K_zp, self.K_hp, self.K_i = law_gains(
            n, servo_gain, selection, K_zp, K_hp, law, K_i
        )
        self.law = law
        self.control_period = check_positive("control_period", control_period)
        self.singular_threshold = check_positive("singular_threshold", singular_threshold)
        self.damping = check_positive("damping", damping, allow_zero=True)
        self._theta = system.fmodel.theta_idx_v
        if type(self).task_jacobian is SymmetricHybridController.task_jacobian:
            self.rank, self.controllable = rest_jacobian_rank(system)  # once per system
        else:  # a subclass's own J_Dtheta
            self.rank, self.controllable = jacobian_rank(self.task_jacobian(SystemState(system)))
        self._xi = np.zeros(12)
        # The law's constant factors, formed once in the order eqs. (27)-(29)
        # apply them (the same values as forming them at every sample).
        free = 1.0 - self.selection
        self._rate_gain = self.selection * self.K_zp
        self._force_gain = free * self.K_hp
        self._xi_gain = self.control_period * free * self.controllable
        self._integral_gain = free * self.K_i
        for arr in (self.selection, self.K_zp, self.K_hp, self.K_i, self.controllable):
            arr.flags.writeable = False  # the gains are fixed at construction
        setup = LawSetup(system, self.selection, self.control_period, self.servo_gain)
        self.terms = TermList([PostureTerm()] if terms is None else terms, setup)

    def reset(self) -> None:
        self._xi[:] = 0.0
        self.terms.reset()

    # ------------------------------------------------------- law interface
    @property
    def needs_state(self) -> bool:
        """Whether a term reads the sampled state (posture task, gravity, inertia feed-forward)."""
        return self.terms.needs_state

    @property
    def uses_sample_torque(self) -> bool:
        """Whether :meth:`sample_torque` gives a torque (a sample-torque term, e.g. gravity)."""
        return self.terms.uses_sample_torque

    def sample_torque(self, state: SystemState) -> np.ndarray | None:
        """The sample-torque terms' sum at ``state`` [N m], or ``None`` (:mod:`flexarm.control.laws.interface`)."""
        return self.terms.sample_torque(state)

    def feedforward_torque(self, state: SystemState) -> np.ndarray:
        """:meth:`sample_torque` as an array: zeros without a sample-torque term ``(n_theta,)`` [N m]."""
        tau = self.terms.sample_torque(state)
        return np.zeros(self._theta.size) if tau is None else tau

    @trusted_output
    def command(self, sample: ControlSample) -> LawOutput:
        """Eqs. (27)-(29) and the terms on a :class:`~flexarm.control.laws.interface.ControlSample`.

        The scenario loop's call; the output of the sample is kept as :attr:`last_output`.
        """
        out = self.law_output(sample)
        return LawOutput(out.velocity_command, out.feedforward_torque)

    def law_output(self, sample: ControlSample, feedforward: bool = True) -> ControlOutput:
        """:meth:`update_measured` on a sample's inputs, kept as :attr:`last_output`.

        Args:
            sample: The control sample.
            feedforward: Evaluate the feed-forward terms (the QP law does so at its own command).
        """
        out = self.update_measured(
            sample.measurement,
            sample.task_jacobian,
            sample.z_desired,
            sample.h_desired,
            sample.z_desired_velocity,
            check=False,
            task_svd=sample.task_svd,
            state=sample.state,
            sample=sample,
            feedforward=feedforward,
        )
        self.last_output = out
        return out

    def feedforward(self, sample, command, unconstrained, motion) -> np.ndarray | None:
        """The feed-forward terms' torque [N m] (:class:`~flexarm.control.laws.terms.FeedforwardStep`)."""
        if not self.terms.has_feedforward:
            return None
        step = FeedforwardStep(self, sample, command, unconstrained, motion)
        return self.terms.feedforward_torque(step)

    def commanded_acceleration(self, sample, command, unconstrained, planned) -> np.ndarray:
        """The joint acceleration the inertia feed-forward feeds forward [rad/s^2]: the plan's, ``planned``."""
        return planned

    # ---------------------------------------------------- the terms, by kind
    @property
    def posture(self) -> PostureTerm | None:
        """The active posture term (:mod:`flexarm.control.laws.posture`), or ``None``."""
        return self.terms.find(PostureTerm)

    @property
    def inertia(self) -> InertiaFeedforward | None:
        """The inertia feed-forward term, or ``None``."""
        return self.terms.find(InertiaFeedforward)

    @property
    def K_zi(self) -> np.ndarray:
        """:math:`S K_{zi}` ``(12,)`` [1/s] of the active position integral (zeros without one)."""
        term = self.terms.find(PositionIntegral)
        return np.zeros(12) if term is None else term.gain

    def inertia_torque(self, sample: ControlSample, command, unconstrained):
        """The inertia term's torque [N m] at a sample, a command and :math:`c` [rad/s], or ``None``."""
        term = self.inertia
        if term is None:
            return None
        return term.feedforward_torque(FeedforwardStep(self, sample, command, unconstrained, None))

    @property
    def integral_state(self) -> np.ndarray:
        """:math:`\\xi`, the integrated force error [N s, N m s]."""
        return self._xi.copy()

    # ------------------------------------------------------------------ pieces
    def task_jacobian(self, state: SystemState, rotation_object_to_world=None) -> np.ndarray:
        """:math:`J_{D\\theta}` (eq. 30) ``(12, n_theta)`` at ``state`` (with :math:`R_a` if known)."""
        return task_jacobian(state, rotation_object_to_world)

    def measure(self, state: SystemState, hand_wrenches) -> TaskMeasurement:
        """Task vectors :math:`z, h` from the state and the wrist wrenches ``(2, 6)`` [N, N m]."""
        return measure_task(state, hand_wrenches)

    def pinv(self, J: np.ndarray, svd=None) -> np.ndarray:
        """The law's inverse of :math:`J_{D\\theta}` (module docstring), from its thin ``svd`` if given."""
        U, s, Vt = np.linalg.svd(J, full_matrices=False) if svd is None else svd
        r = self.rank
        if self.damping > 0:
            return (Vt.T * (s / (s * s + self.damping**2))) @ U.T
        if s[r - 1] < self.singular_threshold * s[0]:
            raise SingularityError(
                f"J_Dtheta is singular: sigma_{r} / sigma_1 = {s[r - 1] / s[0]:.2e} "
                f"< {self.singular_threshold:g} (set damping > 0 for a damped inverse)"
            )
        if r == s.size:  # full rank: the same products without the slices
            return (Vt.T / s) @ U.T
        return (Vt[:r].T / s[:r]) @ U[:, :r].T

    _pinv = pinv

    # ------------------------------------------------------------------ update
    def update(
        self,
        state: SystemState,
        hand_wrenches,
        t: float = 0.0,
        z_desired=None,
        h_desired=None,
        z_desired_velocity=None,
    ) -> ControlOutput:
        """One control sample: eqs. (27)-(29).

        Args:
            state: The sampled state.
            hand_wrenches: Wrist-sensor wrenches ``(2, 6)`` [N, N m].
            t: Sample time [s] (unused by this controller; kept for the interface).
            z_desired: :math:`z_d` ``(12,)`` [m, rad]; orientation parts are rotation vectors.
            h_desired: :math:`h_d` ``(12,)`` [N, N m].
            z_desired_velocity: :math:`\\dot z_d` ``(12,)``, for the optional feed-forward.
        """
        z_d = as_finite_vector("z_desired", z_desired, 12)
        h_d = as_finite_vector("h_desired", h_desired, 12)
        meas = self.measure(state, hand_wrenches)
        J = self.task_jacobian(state, meas.rotation_object_to_world)
        return self.update_measured(meas, J, z_d, h_d, z_desired_velocity, check=False, state=state)

    def update_measured(
        self,
        measurement: TaskMeasurement,
        task_jacobian,
        z_desired,
        h_desired,
        z_desired_velocity=None,
        check: bool = True,
        task_svd=None,
        state: SystemState | None = None,
        sample: ControlSample | None = None,
        feedforward: bool = True,
    ) -> ControlOutput:
        """Eqs. (27)-(29) and the terms from a measurement already taken.

        :meth:`update` is :meth:`measure`, :meth:`task_jacobian` and this; the
        compiled kernel (:meth:`flexarm.kernel.StepKernel.task_sample`) supplies
        the measurement and :math:`J_{D\\theta}` itself, so that both paths share
        this one implementation of the law.

        Args:
            measurement: The task vectors at the sample.
            task_jacobian: :math:`J_{D\\theta}` ``(12, n_theta)`` at the sample.
            z_desired: :math:`z_d` ``(12,)`` [m, rad].
            h_desired: :math:`h_d` ``(12,)`` [N, N m].
            z_desired_velocity: :math:`\\dot z_d` ``(12,)``, for the optional feed-forward.
            check: Validate the inputs (inner loops that built them pass ``False``).
            task_svd: The thin SVD ``(U, s, Vt)`` of ``task_jacobian`` if already
                computed (the kernel gives it); else NumPy's.
            state: The sampled state; needed by the terms that read it (the posture task).
            sample: The control sample, for the terms (given by :meth:`command`).
            feedforward: Evaluate the feed-forward terms at the command.
        """
        z_d, h_d, J = z_desired, h_desired, task_jacobian
        if check:
            z_d, h_d, J = self._checked_inputs(measurement, z_d, h_d, J)
        self.terms.check_state(state)
        meas = measurement
        ez = z_d - meas.z
        ez[3:6] = pin.log3(pin.exp3(z_d[3:6]) @ meas.rotation_object_to_world.T)
        eh = h_d - meas.h
        J_pinv = self._pinv(J, task_svd)
        step = None
        if self.terms.has_task_terms:
            step = TaskStep(self, ez, eh, z_desired_velocity, J, state, sample)
        task_rate = self._rate_gain * ez  # S K_zp e_z
        if step is not None:
            task_rate = self.terms.task_rate(task_rate, step)
        theta_z = J_pinv @ task_rate
        theta_h = self._force_rate(J, eh)
        theta_n = None if step is None else self.terms.joint_rate(step)
        cmd = theta_z + theta_h if theta_n is None else theta_z + theta_h + theta_n
        ff = None
        if feedforward and self.terms.has_feedforward:
            motion = theta_z if theta_n is None else theta_z + theta_n
            ff = self.feedforward(sample, cmd, cmd, motion)
        return ControlOutput(cmd, theta_z, theta_h, meas, ez, eh, theta_n, task_rate, ff)

    def _force_rate(self, J: np.ndarray, h_error: np.ndarray) -> np.ndarray:
        """:math:`\\dot\\theta_h = \\Lambda^{-1}J^T(I - S)[K_{hp}e_h + K_i\\xi]` [rad/s], :math:`\\xi` advanced."""
        force = self._force_gain * h_error  # (I - S) K_hp e_h
        if self.law == "integral":
            self._xi += self._xi_gain * h_error
            force = force + self._integral_gain * self._xi
        return (J.T @ force) / self.servo_gain

    def _checked_inputs(self, measurement, z_d, h_d, J) -> tuple:
        """:meth:`update_measured`'s inputs, checked (field named)."""
        z_d = as_finite_vector("z_desired", z_d, 12)
        h_d = as_finite_vector("h_desired", h_d, 12)
        J = as_finite_matrix("task_jacobian", J, (12, self.servo_gain.size))
        if not isinstance(measurement, TaskMeasurement):
            raise InvalidInputError("measurement", measurement, "a TaskMeasurement")
        return z_d, h_d, J
