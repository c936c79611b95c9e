"""What a robot with flexible joints measures: the measured configuration.

A real arm with elastic gears (:mod:`flexarm.joint_spec`) measures its motor
angles and rates (the encoders sit on the motors), its wrist wrenches (the
force/torque sensors) and, as flexarm's flexible links always assume, its link
deflections (strain gauges); it does **not** measure the twist of the joint
springs. A control law is therefore given the **measured configuration**: the
true configuration with every joint spring at rest, its coordinate and rate 0,

.. math::

    q_m = q\\big|_{e_{joint} = 0}, \\qquad \\dot q_m = \\dot q\\big|_{\\dot e_{joint} = 0},

from which its task vectors :math:`z, h` (the kinematics of :math:`q_m`),
:math:`J_{D\\theta}` and every model-based term (gravity compensation, posture,
feed-forwards) are computed; the physics runs on the true configuration. The
wrist sensors measure the true wrench in their own (hand) frame; the law
expresses it in the world with the measured hand orientation
(:meth:`Measurement.hand_wrenches`).

An arm whose ``link_side_sensors`` is set (the
:class:`~flexarm.cooperative.CooperativeSystem` argument, a configuration's
``[[arm]] link_side_sensors = true``) measures its link-side angles too: its
joint springs are measured, the law sees their true coordinates. A system
without flexible joints, or whose arms all have link-side sensors, has nothing
unmeasured (:attr:`Measurement.active` is false) and every law sees the true
configuration, exactly as before.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Measurement", "unmeasured_springs"]


def unmeasured_springs(system) -> list:
    """The joint springs of ``system`` its sensors do not measure (in ``v`` order).

    Args:
        system: A :class:`~flexarm.cooperative.CooperativeSystem` (its
            ``link_side_sensors``, one flag per arm, and its arms' indices).
    """
    fm = system.fmodel
    sensed = getattr(system, "link_side_sensors", (False, False))
    out = []
    for spring in fm.joint_springs:
        arm = [i for i, a in enumerate(system.arms) if spring.idx_v in a.idx_v]
        if not (arm and sensed[arm[0]]):
            out.append(spring)
    return sorted(out, key=lambda s: s.idx_v)


class Measurement:
    """The measured configuration of a system (module docstring).

    Args:
        system: The :class:`~flexarm.cooperative.CooperativeSystem`.

    Attributes:
        idx_q: Coordinates in ``q`` the sensors do not see (the unmeasured joint springs).
        idx_v: Their indices in ``v``.
        active: Whether anything is unmeasured (else the law sees the true state).
    """

    def __init__(self, system):
        springs = unmeasured_springs(system)
        self.idx_q = np.array([s.idx_q for s in springs], dtype=int)
        self.idx_v = np.array([s.idx_v for s in springs], dtype=int)
        self.active = bool(springs)
        self._rest = np.array([s.rest for s in springs], dtype=float)

    def configuration(self, q) -> np.ndarray:
        """:math:`q_m`: ``q`` with the unmeasured joint springs at rest [rad, m] (a copy)."""
        q_m = np.array(q, dtype=float)
        q_m[self.idx_q] = self._rest
        return q_m

    def velocity(self, v) -> np.ndarray:
        """:math:`\\dot q_m`: ``v`` with the unmeasured springs' rates 0 [rad/s, m/s] (a copy)."""
        v_m = np.array(v, dtype=float)
        v_m[self.idx_v] = 0.0
        return v_m

    @staticmethod
    def hand_wrenches(true_state, measured_state, f_h) -> np.ndarray:
        """The wrist wrenches as the law sees them, world-aligned with the measured hand frames.

        Each sensor reads :math:`R_h^T f` in its own frame (the true hand
        rotation :math:`R_h`); the law rotates the reading back with the
        measured rotation :math:`R_{h,m}`: :math:`f_m = R_{h,m} R_h^T f`, force
        and moment alike.

        Args:
            true_state: The :class:`~flexarm.state.SystemState` of the true configuration.
            measured_state: The one of the measured configuration.
            f_h: The true wrenches of the hands on the object, world-aligned at the
                hand frames ``(2, 6)`` [N, N m].
        """
        out = np.empty((2, 6))
        for i in range(2):
            R = measured_state.transform_hand_to_world[i].rotation
            R = R @ true_state.transform_hand_to_world[i].rotation.T
            out[i, :3] = R @ f_h[i, :3]
            out[i, 3:] = R @ f_h[i, 3:]
        return out
