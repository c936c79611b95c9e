"""Which terms of the hybrid law the kernel runs, and their constants as arrays.

The compiled hybrid law (:mod:`flexarm.control.scenario.compiled_law`) runs the law
with these built-in terms, each exactly as its Python class computes it
(``kernel/src/hybrid_terms.cpp``):

* :class:`~flexarm.control.laws.gravity_compensation.GravityCompensation`, the
  sample torque :math:`g_\\theta(q)` (Pinocchio's ``computeGeneralizedGravity`` on
  the kernel's copy of the model);
* :class:`~flexarm.control.laws.velocity_feedforward.VelocityFeedforward`, the task
  rate :math:`S\\dot z_d`;
* :class:`~flexarm.control.laws.gains.PositionIntegral`, the task rate
  :math:`K_{zi}\\zeta` with its clipped integral;
* :class:`~flexarm.control.laws.friction_feedforward.FrictionFeedforward`, the
  feed-forward :math:`c\\,v + F_c\\tanh(v/v_b)` at the commanded motion;
* :class:`~flexarm.control.laws.posture.PostureTerm`, the null-space posture rate of
  the redundant arms (the compiled QP law's ``posture_rate``, Eigen's SVD).

A law with any other active term (the inertia feed-forward, a user's term), a subclass of one of these, an instance that overrides one of their
methods, a kind listed twice or a held position integral keeps the Python loop: :func:`term_constants`
returns ``None``.

*Decision.* With the friction feed-forward or the posture task the compiled law
agrees with the Python law to rounding, not bit for bit: NumPy evaluates ``tanh``
with its own SIMD code, which differs from the C library's by an ulp at about a
quarter of the arguments on this machine (and differently on others), and the posture
task's null-space projector comes from Eigen's SVD rather than LAPACK's (the same
projector to rounding); every other term gives the Python law's doubles
(``tests/test_compiled_terms.py``).
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.friction_feedforward import FrictionFeedforward
from flexarm.control.laws.gains import PositionIntegral
from flexarm.control.laws.gravity_compensation import GravityCompensation
from flexarm.control.laws.posture import PostureTerm
from flexarm.control.laws.velocity_feedforward import VelocityFeedforward
from flexarm.control.scenario.compiled_qp import posture_setup
from flexarm.kernel_law import TermConstants, no_terms
from flexarm.kernel_qp_law import model_setup

__all__ = ["COMPILED_TERMS", "term_constants"]

#: The term classes the kernel runs, and the methods an instance must not override.
COMPILED_TERMS = {
    GravityCompensation: ("sample_torque", "setup"),
    VelocityFeedforward: ("task_rate", "setup"),
    PositionIntegral: ("task_rate", "rate", "setup", "reset"),
    FrictionFeedforward: ("feedforward_torque", "torque", "setup"),
    PostureTerm: ("joint_rate", "rate", "error", "setup"),
}


def term_constants(law) -> TermConstants | None:
    """The constants of ``law``'s active terms, or ``None`` if one is not compiled.

    Args:
        law: A :class:`~flexarm.control.laws.hybrid.SymmetricHybridController`.
    """
    active = [t for t in law.terms.terms if t.active]
    if not active:
        return no_terms()
    if len({type(t) for t in active}) < len(active):  # one state per kind in the kernel
        return None
    for term in active:
        methods = COMPILED_TERMS.get(type(term))
        if methods is None or any(m in vars(term) for m in methods):
            return None
        if isinstance(term, PositionIntegral) and term.hold:
            return None
    system = law.system
    gravity = any(isinstance(t, GravityCompensation) for t in active)
    posture = next((t for t in active if isinstance(t, PostureTerm)), None)
    kinematics = model_setup(system) if gravity or posture is not None else None
    posture = None if posture is None else posture_setup(law)
    rates = tuple(_rate_kind(t) for t in active if "task_rate" in t.kinds)
    velocity = next((t for t in active if isinstance(t, VelocityFeedforward)), None)
    selection = np.zeros(12) if velocity is None else np.asarray(velocity.selection, float)
    integral = next((t for t in active if isinstance(t, PositionIntegral)), None)
    zeros = np.zeros(12)
    bounds = (
        (zeros, zeros, zeros)
        if integral is None
        else (integral.gain, integral.step, integral.bound)
    )
    friction = next((t for t in active if isinstance(t, FrictionFeedforward)), None)
    constants = None if friction is None else _friction(friction, law.servo_gain.size)
    return TermConstants(kinematics, gravity, posture, rates, selection, bounds, constants)


def _rate_kind(term) -> str:
    return "velocity" if isinstance(term, VelocityFeedforward) else "integral"


def _friction(term: FrictionFeedforward, n: int) -> tuple:
    dyn = term.joint_dynamics
    band = np.full(n, float(dyn.velocity_band))
    return (np.asarray(dyn.damping, float), np.asarray(dyn.friction, float), band)
