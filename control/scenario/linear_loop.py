"""The sampled closed loop: linear plant (eq. 34) and the linearised hybrid controller.

The controller of :mod:`flexarm.control.laws.hybrid` is linearised at the operating
point by central finite differences through :meth:`SymmetricHybridController.update`
itself (the plant's sensors are linear, :class:`~flexarm.control.scenario.linear_plant.LinearPlant`),
with references :math:`z_d, h_d` equal to the measured :math:`z, h` at the point
(a closed-loop equilibrium when the holding command :math:`\\dot\\theta_{c0}` is
zero, as for ADAM, whose joints carry no gravity torque):

.. math::

    \\delta\\dot\\theta_c(k) = F_x x(k) + F_u\\,\\delta\\dot\\theta_c(k-1) + G\\,\\xi(k),
    \\qquad \\xi(k+1) = \\xi(k) - T_s P (H_x x(k) + H_u\\,\\delta\\dot\\theta_c(k-1))

(:math:`\\delta\\dot\\theta_c(k-1)` enters through the wrist sensors, which see the
servo torque of the command held since the last sample; :math:`\\xi` only for the
integral law, in its active directions :math:`P`). The loop state
:math:`w = [x;\\; \\delta\\dot\\theta_c(k-1);\\; \\xi]` evolves as
:math:`w(k+1) = \\Phi_{cl} w(k)`:

.. math::

    \\Phi_{cl} = \\begin{bmatrix} \\Phi + \\Gamma F_x & \\Gamma F_u & \\Gamma G \\\\
    F_x & F_u & G \\\\ -T_s P H_x & -T_s P H_u & I \\end{bmatrix}.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario.linear_plant import LinearPlant
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import ConvergenceError, InvalidInputError
from flexarm.input_checks import check_positive
from flexarm.linearize import Linearization, linearize, rest_operating_point
from flexarm.modes import ModalTable, discrete_modes, locked_modes, servo_modes
from flexarm.state import SystemState

__all__ = [
    "ModalAnalysis",
    "SampledLoop",
    "experiment_controller",
    "k_hp_stability_limit",
    "modal_analysis",
    "sampled_loop",
]


class SampledLoop(NamedTuple):
    """The discrete closed loop :math:`w(k+1) = \\Phi_{cl} w(k)` (module docstring).

    Attributes:
        Phi: :math:`\\Phi_{cl}`.
        sample_time: :math:`T_s` [s].
        n_plant: Size of the plant state :math:`x` (its first entries).
        n_command: Size of the held command.
        n_integral: Number of integrator states.
        basis: :math:`N` (maps the plant's :math:`\\xi` to :math:`\\delta q`).
    """

    Phi: np.ndarray
    sample_time: float
    n_plant: int
    n_command: int
    n_integral: int
    basis: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """:math:`\\max|z|`; the loop is stable when it is below 1."""
        return float(np.max(np.abs(np.linalg.eigvals(self.Phi))))

    def modes(self) -> ModalTable:
        """Eigenvalues as frequency and damping (:func:`flexarm.modes.discrete_modes`)."""
        z, V = np.linalg.eig(self.Phi)
        n = self.n_plant // 2
        return discrete_modes("loop", z, self.basis @ V[n : 2 * n], self.sample_time)


def sampled_loop(
    plant: LinearPlant, controller: SymmetricHybridController, fd_step: float = 1e-6
) -> SampledLoop:
    """Linearise ``controller`` on ``plant`` and close the loop (module docstring).

    Args:
        plant: The ZOH plant; its sample time must equal the controller's period.
        controller: The hybrid controller (its integral state is reset).
        fd_step: Central-difference step [plant state units, rad/s].
    """
    if not isinstance(plant, LinearPlant):
        raise InvalidInputError("plant", plant, "a LinearPlant")
    if not isinstance(controller, SymmetricHybridController):
        raise InvalidInputError("controller", controller, "a SymmetricHybridController")
    T = plant.sample_time
    if abs(controller.control_period - T) > 1e-12 * T:
        raise InvalidInputError(
            "controller.control_period", controller.control_period, f"the plant's {T} s"
        )
    h = check_positive("fd_step", fd_step)
    F, H = _law_jacobians(plant, controller, h)
    nx, nu = plant.x.size, F.shape[0]
    S = controller.selection
    active = np.flatnonzero((1.0 - S) * controller.controllable * controller.K_i)
    ni = active.size
    state = SystemState(plant.system, plant.linearization.point.q)
    J0 = controller.task_jacobian(state)
    G = (J0.T[:, active] * controller.K_i[active]) / controller.servo_gain[:, None]
    Phi, Gamma = plant.discrete.Phi, plant.discrete.Gamma
    n = nx + nu + ni
    cl = np.zeros((n, n))
    cl[:nx, :nx] = Phi + Gamma @ F[:, :nx]
    cl[:nx, nx : nx + nu] = Gamma @ F[:, nx:]
    cl[:nx, nx + nu :] = Gamma @ G
    cl[nx : nx + nu, : nx + nu] = F
    cl[nx : nx + nu, nx + nu :] = G
    cl[nx + nu :, : nx + nu] = -T * H[active]
    cl[nx + nu :, nx + nu :] = np.eye(ni)
    return SampledLoop(cl, T, nx, nu, ni, plant.linearization.coordinates.basis)


def _law_jacobians(plant: LinearPlant, controller, h: float):
    """Central differences of the law's command and measured task force in ``(x, u_prev)``.

    Returns:
        ``(F, H)``: :math:`\\partial\\dot\\theta_c/\\partial(x, u)` ``(n_u, n_x + n_u)`` and
        :math:`\\partial h/\\partial(x, u)` ``(12, n_x + n_u)``, about the operating point,
        the law's integral state reset at every evaluation (the plant and the law are
        left reset).
    """
    system = plant.system
    u0 = plant.linearization.point.velocity_command
    nx, nu = plant.x.size, u0.size
    state = SystemState(system, plant.linearization.point.q)
    plant.reset()
    meas0 = controller.measure(state, plant.hand_wrenches(u0))
    z_d, h_d = meas0.z.copy(), meas0.h.copy()

    def evaluate(x, u_prev):
        plant.reset(x)
        q, v = plant.configuration()
        state.update(q, v, check=False)
        f_h = plant.hand_wrenches(u_prev)
        controller.reset()
        out = controller.update(state, f_h, 0.0, z_d, h_d)
        return out.velocity_command, out.measurement.h

    F = np.empty((nu, nx + nu))
    H = np.empty((12, nx + nu))
    x0 = np.zeros(nx)
    for j in range(nx + nu):
        d = np.zeros(nx + nu)
        d[j] = h
        up, hp = evaluate(x0 + d[:nx], u0 + d[nx:])
        um, hm = evaluate(x0 - d[:nx], u0 - d[nx:])
        F[:, j] = (up - um) / (2 * h)
        H[:, j] = (hp - hm) / (2 * h)
    plant.reset()
    controller.reset()
    return F, H


def experiment_controller(
    system: CooperativeSystem, servo_gain, experiment=None, law: str = "paper", K_hp=None
) -> SymmetricHybridController:
    r"""The hybrid controller with the gains and sample time of an experiment.

    Args:
        system: The cooperative system.
        servo_gain: :math:`\Lambda` [N m s/rad].
        experiment: :class:`~flexarm.control.scenario.run.Experiment` (default: the paper's).
        law: ``"paper"`` or ``"integral"``.
        K_hp: Force gain [-] replacing the experiment's (for root loci).
    """
    from flexarm.control.scenario.run import Experiment

    return (experiment or Experiment()).controller(system, servo_gain, law, K_hp=K_hp)


def k_hp_stability_limit(
    plant: LinearPlant,
    servo_gain,
    experiment=None,
    law: str = "paper",
    bracket: tuple[float, float] = (0.0, 3.0),
    tol: float = 1e-4,
) -> float:
    """The force gain :math:`K_{hp}` (all 12 entries) at which the sampled loop loses stability.

    Bisection on the spectral radius of :func:`sampled_loop`; the other gains are
    those of ``experiment``.

    Args:
        plant: The ZOH plant.
        servo_gain: :math:`\\Lambda` [N m s/rad].
        experiment: Gains and sample time (default: the paper's).
        law: Control law.
        bracket: ``(stable, unstable)`` values of :math:`K_{hp}` [-].
        tol: Width of the final bracket [-].

    Raises:
        ConvergenceError: the bracket does not contain a stability boundary.
    """
    lo, hi = (float(b) for b in bracket)

    def radius(k):
        ctrl = experiment_controller(plant.system, servo_gain, experiment, law, K_hp=k)
        return sampled_loop(plant, ctrl).spectral_radius

    if not radius(lo) < 1.0 < radius(hi):
        raise ConvergenceError(
            f"K_hp bracket {bracket} does not contain the stability limit "
            f"(spectral radii {radius(lo):.4f}, {radius(hi):.4f})"
        )
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius(mid) < 1.0 else (lo, mid)
    return 0.5 * (lo + hi)


class ModalAnalysis(NamedTuple):
    """The three modal tables of a cooperative system at a rest posture.

    Attributes:
        linearization: The linearisation used.
        locked: Joints locked.
        servo: Servo loop closed, controller off.
        loop: Full sampled loop with the hybrid controller.
        loop_spectral_radius: :math:`\\max|z|` of the sampled loop.
    """

    linearization: Linearization
    locked: ModalTable
    servo: ModalTable
    loop: ModalTable
    loop_spectral_radius: float

    def to_dict(self) -> dict:
        """JSON-ready tables."""
        return {
            "locked": self.locked.to_dict(),
            "servo": self.servo.to_dict(),
            "loop": self.loop.to_dict(),
            "loop_spectral_radius": self.loop_spectral_radius,
        }


def modal_analysis(
    system: CooperativeSystem | None = None,
    servo=None,
    experiment=None,
    law: str = "paper",
    q=None,
) -> ModalAnalysis:
    """Modal tables (locked / servo / sampled loop) at the rest posture near ``q``.

    Args:
        system: Any cooperative system (default: the ADAM pair).
        servo: :class:`~flexarm.control.scenario.servo.VelocityServo` (default: ADAM's).
        experiment: Controller gains and sample time (default: the paper's).
        law: Control law of the loop case.
        q: Posture whose joint angles are held for the rest state (default ``system.q0``).
    """
    from flexarm.control.scenario.run import Experiment
    from flexarm.control.scenario.servo import VelocityServo

    if system is None:
        from flexarm.adam.system import adam_system

        system = adam_system()
    exp = experiment or Experiment()
    gain = (servo or VelocityServo.adam()).gain
    point = rest_operating_point(system, gain, q)
    lin = linearize(system, point)
    plant = LinearPlant(system, lin, exp.control_period)
    loop = sampled_loop(plant, experiment_controller(system, gain, exp, law))
    return ModalAnalysis(
        lin, locked_modes(lin, system), servo_modes(lin), loop.modes(), loop.spectral_radius
    )
