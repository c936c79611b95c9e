"""Time steps of the compliant grasp, and its held initial state.

No part of the compliant grasp is a constraint (normal, friction, torsion and
tilt are all patch springs), so a step is an unconstrained linear system,
built and then solved (a dense LU solve instead of the rigid grasp's
ProxSuite KKT):

.. math::

    (M + \\Delta t\\,D [+ \\Delta t^2 K_{ee}])\\,v^+ = M v + \\Delta t\\,(L\\tau
    + L\\Lambda\\dot\\theta_c - K(e - e_0) - h - g - J_d^T w), \\qquad
    q^+ = q \\oplus \\Delta t\\, v^+

with the servo, structural damping and URDF joint friction (linearised about
:math:`v`) in :math:`D` implicit as in
:class:`flexarm.integrator.SemiImplicitEuler` and the patch wrench :math:`w`
explicit (symplectic Euler on the contact springs: stable for
:math:`\\omega_c\\Delta t < 2`). After the step the anchors slide
(:func:`~flexarm.contact.friction.slide_anchor`). :class:`CompliantRK4` is
classical RK4 with the anchors frozen during the step, for energy studies.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, SolverError
from ..input_checks import check_positive
from ..state import SystemState
from ..step_springs import implicit_spring_terms
from .friction import slide_anchor
from .system import CompliantState, CompliantSystem

__all__ = ["CompliantEuler", "CompliantRK4", "CompliantStep", "held_state"]


class CompliantStep(NamedTuple):
    """One step's linear system :math:`H v^+ = r` (see the module docstring).

    Attributes:
        H: Step matrix ``(nv, nv)``, symmetric positive definite.
        rhs: Right-hand side ``(nv,)``.
    """

    H: np.ndarray
    rhs: np.ndarray

    def solve(self) -> np.ndarray:
        """:math:`v^+` (LAPACK ``gesv``; for these 20x20 systems faster than a
        Cholesky through SciPy's wrappers)."""
        try:
            return np.linalg.solve(self.H, self.rhs)
        except np.linalg.LinAlgError as exc:
            raise SolverError("the step matrix is singular") from exc


def _slide(state: CompliantState) -> np.ndarray:
    """Return-map the anchors at the state; returns which contacts slid."""
    cf = state.contact_forces()
    slid = np.zeros(2, dtype=bool)
    anchor = state.anchor.copy()
    for i in range(2):
        anchor[i], slid[i] = slide_anchor(
            state.csystem.params, state.d[i], state.anchor[i], cf.normal_force[i]
        )
    if slid.any() or not cf.closed.all():
        state.anchor = anchor  # (invalidates the cached contact forces)
    return slid


def _arm_force(state: CompliantState, tau, damping: bool) -> np.ndarray:
    """:math:`L(\\tau [+ \\tau_f]) - K(e - e_0) [- C\\dot e] - h - g - J_d^T w`.

    With ``damping`` the structural damping and the URDF joint friction
    :math:`\\tau_f` (:mod:`flexarm.joint_dynamics`) are explicit here (RK4);
    without, the Euler step takes both implicitly.
    """
    arms = state.csystem.arms
    f = -state.nle
    e_v = arms.e_idx_v
    f[e_v] += arms.elastic_force(
        state.q[arms.e_idx_q] - arms.e_rest, state.v[e_v] if damping else None
    )
    if tau is not None:
        f[arms.theta_idx_v] += tau
    if damping and arms.joint_dynamics is not None:
        f[arms.theta_idx_v] += arms.joint_dynamics.torque(state.v[arms.theta_idx_v])
    return f + state.contact_forces().generalized


class CompliantEuler:
    """Semi-implicit Euler step of the compliant grasp (module docstring).

    Args:
        csystem: The compliant system.
        dt: Step [s].
        damping: Include the arms' structural damping (implicit).
        implicit_springs: Add :math:`\\Delta t^2 K_{ee}` of the arm springs.
    """

    def __init__(
        self, csystem: CompliantSystem, dt: float, damping: bool = True, implicit_springs=False
    ):
        self.csystem = csystem
        self.dt = check_positive("dt", dt)
        arms = csystem.arms
        self._d, self._extra = implicit_spring_terms(
            arms, csystem.nv, self.dt, damping, implicit_springs
        )
        self._diag = np.diag_indices(csystem.nv)
        self.last_slid = np.zeros(2, dtype=bool)

    def build(self, state: CompliantState, tau=None, servo_gain=None, velocity_command=None):
        """The :class:`CompliantStep` at ``state`` (arguments as :meth:`step`)."""
        dt = self.dt
        th = self.csystem.arms.theta_idx_v
        f = _arm_force(state, tau, damping=False)
        d = self._d.copy()
        if servo_gain is not None:
            d[th] += servo_gain
            if velocity_command is not None:
                f[th] += servo_gain * velocity_command
        jd = self.csystem.arms.joint_dynamics
        if jd is not None:  # URDF joint friction, linearised about v: implicit like the servo
            v_th = state.v[th]
            lin = jd.linearization(v_th)
            d[th] += lin.slope
            f[th] += lin.torque + lin.slope * v_th
        H = state.M.copy()
        H[self._diag] += dt * d
        if self._extra is not None:
            H += self._extra
        rhs = state.M @ state.v + dt * f
        if self.csystem.params.friction_model == "regularized":
            self._implicit_band(state, H, rhs)
        return CompliantStep(H, rhs)

    def _implicit_band(self, state: CompliantState, H, rhs) -> None:
        r"""Inside the band the regularised friction is a viscous damper of
        :math:`\mu F_n / v_\epsilon` (about 3000 N s/m for ADAM: explicitly
        unstable at 1 ms on a 0.5 kg box), so it is taken implicitly:
        :math:`\Delta t\,J_d^T D J_d` joins the step matrix and its explicit
        part leaves the right-hand side."""
        p, dt = self.csystem.params, self.dt
        cf = state.contact_forces()
        r_eff = p.torsional_radius
        for i in range(2):
            if not cf.closed[i]:
                continue
            D = np.zeros(6)
            mu_n = p.friction_coefficient * cf.normal_force[i]
            u_dot = state.d_dot[i]
            if np.hypot(u_dot[1], u_dot[2]) < p.velocity_band:
                D[1:3] = mu_n / p.velocity_band
            if abs(u_dot[3]) * r_eff < p.velocity_band:
                D[3] = mu_n * r_eff**2 / p.velocity_band
            if D.any():
                J = state.J_d[i]
                H += dt * (J.T * D) @ J
                rhs += dt * J.T @ (D * u_dot)

    def step(self, state: CompliantState, tau=None, servo_gain=None, velocity_command=None):
        """Advance ``state`` by one step in place.

        Args:
            state: The state (its anchors slide at the end of the step).
            tau: Joint torques ``(n_theta,)`` [N m].
            servo_gain: Servo gains :math:`\\Lambda` ``(n_theta,)`` [N m s/rad], implicit.
            velocity_command: :math:`\\dot\\theta_c` ``(n_theta,)`` [rad/s].
        """
        v_next = self.build(state, tau, servo_gain, velocity_command).solve()
        q_next = pin.integrate(state.model, state.q, v_next * self.dt)
        state.update(q_next, v_next, check=False)
        self.last_slid = _slide(state)


class CompliantRK4:
    """Classical RK4 on the compliant grasp, anchors frozen within a step.

    Args:
        csystem: The compliant system.
        dt: Step [s].
        damping: Include the arms' structural damping.
    """

    def __init__(self, csystem: CompliantSystem, dt: float, damping: bool = True):
        self.csystem = csystem
        self.dt = check_positive("dt", dt)
        self.damping = bool(damping)
        self._stage = None

    def _acc(self, state: CompliantState, tau) -> np.ndarray:
        f = _arm_force(state, tau(state) if callable(tau) else tau, self.damping)
        return CompliantStep(state.M, f).solve()

    def step(self, state: CompliantState, tau=None) -> None:
        """Advance ``state`` by one step in place (then slide the anchors).

        Args:
            state: The state.
            tau: Joint torques ``(n_theta,)`` [N m], or ``tau(stage_state)``
                evaluated at every stage (e.g. a joint-space spring).
        """
        dt, model = self.dt, self.csystem.model
        if self._stage is None:
            self._stage = CompliantState(self.csystem, state.q, state.v, state.anchor)
        st = self._stage
        st.anchor = state.anchor
        q0, v0 = state.q, state.v
        kv, ka = v0, self._acc(state, tau)
        ks = [(kv, ka)]
        for c in (0.5, 0.5, 1.0):
            vs = v0 + c * dt * ka
            st.update(pin.integrate(model, q0, c * dt * kv), vs, check=False)
            kv, ka = vs, self._acc(st, tau)
            ks.append((kv, ka))
        w = (1.0, 2.0, 2.0, 1.0)
        dq = dt / 6.0 * sum(wi * k[0] for wi, k in zip(w, ks, strict=True))
        dv = dt / 6.0 * sum(wi * k[1] for wi, k in zip(w, ks, strict=True))
        state.update(pin.integrate(model, q0, dq), v0 + dv, check=False)
        _slide(state)


def _held_stretch(p, w) -> np.ndarray:
    """The patch stretch that carries the patch-axes wrench ``w`` ``(6,)`` [N, N m].

    Normal penetration :math:`F_n/k_n` (just open without a push), bristles
    :math:`F_t/k_t` capped at the Coulomb limit, torsion capped at its limit, tilt.
    """
    k = p.stiffness_vector
    mu = p.friction_coefficient
    stretch = np.zeros(6)
    f_n = max(float(w[0]), 0.0)
    stretch[0] = f_n / k[0] if f_n > 0 else -1e-12
    f_t = w[1:3]
    norm = float(np.linalg.norm(f_t))
    if norm > mu * f_n:
        f_t = f_t * (mu * f_n / norm) if norm > 0 else f_t
    stretch[1:3] = f_t / k[1]
    limit = mu * f_n * p.torsional_radius
    stretch[3] = np.clip(w[3], -limit, limit) / k[3]
    stretch[4:6] = w[4:6] / k[4:6]
    return stretch


def held_state(csystem: CompliantSystem, rigid_state: SystemState, hand_wrenches) -> CompliantState:
    """The compliant state that continues a rigid grasp's state, holding its wrenches.

    The arms keep ``rigid_state``'s ``(q, v)``; the object takes the pose and
    twist of the object frame carried by hand 1; each patch's anchor is solved
    so that the patch exerts the given hand wrench (normal penetration
    :math:`F_n/k_n`, bristle stretch :math:`F_t/k_t`, ...). Where the friction
    needed exceeds the Coulomb limit, the bristle starts at the limit: the
    object then slides at once. A hand that does not push (:math:`F_n \\le 0`)
    starts just open. Moment components about axes the hand cannot turn
    about (the in-plane axes of a planar arm) are dropped: the rigid split puts
    them on the arm's structure, a patch could carry them only with an
    internal pre-tilt; the object then settles in a few milliseconds.

    Args:
        csystem: The compliant system (same arms as ``rigid_state``'s system).
        rigid_state: The rigid grasp's state.
        hand_wrenches: Wrench each hand exerts on the object, world-aligned at
            the hand frame, ``(2, 6)`` [N, N m] (``ForwardDynamics.f_h``).
    """
    f_h = np.asarray(hand_wrenches, dtype=float)
    if f_h.shape != (2, 6) or not np.all(np.isfinite(f_h)):
        raise InvalidInputError("hand_wrenches", f_h, "a finite (2, 6) array [N, N m]")
    if rigid_state.q.shape != (csystem.n_arm_q,):
        raise InvalidInputError(
            "rigid_state", rigid_state.q.shape, f"{csystem.n_arm_q} arm coordinates"
        )
    T = rigid_state.transform_object_to_world[0]
    twist = rigid_state.J_object[0] @ rigid_state.v
    R = T.rotation
    q = csystem.configuration(rigid_state.q, T)
    v = np.concatenate([rigid_state.v, R.T @ twist[:3], R.T @ twist[3:]])
    state = CompliantState(csystem, q, v)
    anchor = np.zeros((2, 6))
    for i in range(2):
        lever, Ro = state.offset_hand_to_patch[i], state.rotation_patch_to_world[i]
        force = f_h[i, :3]
        moment = f_h[i, 3:] - np.cross(lever, force)  # at the patch origin
        # Moments the hand cannot produce by rotating (a planar arm's in-plane
        # axes) are carried by the arm's structure in the rigid split; a patch
        # would need an internal pre-tilt for them, so they are left out.
        U, sv, _ = np.linalg.svd(rigid_state.J_hand[i, 3:], full_matrices=False)
        U = U[:, sv > 1e-9 * max(sv[0], 1e-12)]
        moment = U @ (U.T @ moment)
        w = np.concatenate([Ro.T @ force, Ro.T @ moment])
        anchor[i] = state.d[i] - _held_stretch(csystem.params, w)
    state.set_anchor(anchor)
    state.update(q, v, check=False)
    return state
