"""Joint friction from the URDF: viscous damping and regularised Coulomb friction.

A URDF joint's ``<dynamics damping="c" friction="F_c"/>`` gives, on each
actuated joint :math:`\\theta_j`, the torque

.. math::

    \\tau_{f,j} = -c_j\\,\\dot\\theta_j - F_{c,j}\\tanh(\\dot\\theta_j / v_b)

*Decision (the URDF is silent on the friction law):* Coulomb friction is
regularised with a ``tanh`` of band :math:`v_b` (default
:data:`DEFAULT_FRICTION_BAND` = 1e-3 rad/s or m/s): above a few :math:`v_b`
it is the full :math:`F_c`; inside the band it is a steep viscous law of slope
:math:`F_c/v_b`. A joint loaded below :math:`F_c` therefore does not stick
exactly: it creeps at about :math:`v_b\\,\\mathrm{artanh}(\\tau/F_c)`, a speed
inside the band. The integrators apply :math:`\\tau_f` in the generalised
force (:func:`flexarm.dynamics.generalized_force`, so ``forward_dynamics`` and
``RK4``); :class:`flexarm.integrator.SemiImplicitEuler` treats it implicitly,
linearised about the current velocity (:meth:`JointDynamics.linearization`),
so a narrow band does not limit the step. ``RK4`` treats it explicitly: its
step must resolve the band's rate :math:`F_c/(v_b I)` (``I`` the joint's
inertia), which its stable-step check does not include.

Only actuated joints (:math:`\\theta`) get joint dynamics; the passive spring
joints have their own structural damping. Pinocchio reads ``<dynamics>`` into
``model.damping`` and ``model.friction``; :func:`read_joint_dynamics` takes it
from there and rejects negative or non-finite values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import URDFError
from .input_checks import check_positive

__all__ = [
    "DEFAULT_FRICTION_BAND",
    "FrictionLinearization",
    "JointDynamics",
    "check_dynamics_elements",
    "read_joint_dynamics",
]

#: Velocity band :math:`v_b` of the ``tanh`` regularisation [rad/s or m/s].
DEFAULT_FRICTION_BAND = 1e-3


class FrictionLinearization(NamedTuple):
    """:math:`\\tau_f(\\dot\\theta + \\delta) \\approx \\tau_0 - D\\,\\delta`.

    Attributes:
        torque: :math:`\\tau_0 = \\tau_f(\\dot\\theta)` [N m or N].
        slope: :math:`D = -\\partial\\tau_f/\\partial\\dot\\theta \\ge 0`
            (diagonal) [N m s/rad or N s/m].
    """

    torque: np.ndarray
    slope: np.ndarray


@dataclass(frozen=True, eq=False)
class JointDynamics:
    """Damping and Coulomb friction of the actuated joints (``theta_idx_v`` order).

    Attributes:
        damping: Viscous coefficients :math:`c` ``(n_theta,)`` [N m s/rad or N s/m].
        friction: Coulomb levels :math:`F_c` ``(n_theta,)`` [N m or N].
        velocity_band: Regularisation band :math:`v_b` [rad/s or m/s].
        joint_names: The joints, for messages.
    """

    damping: np.ndarray
    friction: np.ndarray
    velocity_band: float = DEFAULT_FRICTION_BAND
    joint_names: tuple[str, ...] = ()

    @property
    def active(self) -> bool:
        """Whether any coefficient is non-zero."""
        return bool(np.any(self.damping) or np.any(self.friction))

    def torque(self, joint_velocity) -> np.ndarray:
        """:math:`\\tau_f = -c\\dot\\theta - F_c\\tanh(\\dot\\theta/v_b)` [N m or N]."""
        v = np.asarray(joint_velocity, dtype=float)
        return -self.damping * v - self.friction * np.tanh(v / self.velocity_band)

    def linearization(self, joint_velocity) -> FrictionLinearization:
        """Torque and slope at ``joint_velocity``, for implicit steps.

        .. math::

            D = c + \\frac{F_c}{v_b}\\,\\mathrm{sech}^2(\\dot\\theta/v_b)
        """
        v = np.asarray(joint_velocity, dtype=float)
        th = np.tanh(v / self.velocity_band)
        torque = -self.damping * v - self.friction * th
        slope = self.damping + (self.friction / self.velocity_band) * (1.0 - th * th)
        return FrictionLinearization(torque, slope)


def check_dynamics_elements(urdf_text: str) -> None:
    """Reject negative or non-finite ``<dynamics damping friction>`` in a URDF.

    Run before Pinocchio parses the file (Pinocchio turns a negative friction
    into an opaque error of its own).

    Raises:
        URDFError: naming the joint, the attribute and the value.
    """
    from .urdf_read import parse_urdf_xml

    root = parse_urdf_xml(urdf_text, "the URDF")
    for joint in root.iter("joint"):
        for dyn in joint.findall("dynamics"):
            for attr, unit in (("damping", "N m s/rad or N s/m"), ("friction", "N m or N")):
                raw = dyn.get(attr)
                if raw is None:
                    continue
                try:
                    x = float(raw)
                except ValueError:
                    x = float("nan")
                if not np.isfinite(x) or x < 0.0:
                    raise URDFError(
                        f"joint {joint.get('name')!r}: <dynamics {attr}> = {raw!r}, expected "
                        f"a finite value >= 0 [{unit}]"
                    )


def read_joint_dynamics(
    model: pin.Model,
    theta_idx_v,
    velocity_band: float = DEFAULT_FRICTION_BAND,
) -> JointDynamics:
    """The joint dynamics of the actuated joints of a model built from a URDF.

    Args:
        model: The Pinocchio model (``model.damping``, ``model.friction`` filled
            from ``<dynamics>``).
        theta_idx_v: Indices in ``v`` of the actuated joints.
        velocity_band: :math:`v_b` [rad/s or m/s], > 0.

    Raises:
        URDFError: a negative or non-finite damping or friction (the message
            names the joint, the attribute and the value).
        InvalidInputError: ``velocity_band`` not > 0.
    """
    band = check_positive("friction_band", velocity_band)
    idx = np.asarray(theta_idx_v, dtype=int)
    joint_of_v = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        for k in range(jm.idx_v, jm.idx_v + jm.nv):
            joint_of_v[k] = model.names[j]
    names = tuple(joint_of_v.get(int(k), "?") for k in idx)
    damping = np.asarray(model.damping, dtype=float)[idx].copy()
    friction = np.asarray(model.friction, dtype=float)[idx].copy()
    for attr, values, unit in (
        ("damping", damping, "N m s/rad or N s/m"),
        ("friction", friction, "N m or N"),
    ):
        for name, x in zip(names, values, strict=True):
            if not np.isfinite(x) or x < 0.0:
                raise URDFError(
                    f"joint {name!r}: <dynamics {attr}> = {x!r}, expected a finite value "
                    f">= 0 [{unit}]"
                )
    return JointDynamics(damping, friction, band, names)
