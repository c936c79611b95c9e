"""Joint-space checks and locked joints: limits, continuous joints, reduced models.

* :func:`lock_joints` keeps joints rigid at given values by removing them from
  the model with ``pin.buildReducedModel`` (a locked gripper finger, a joint the
  task does not use). The bodies they carry stay, welded at the given value.
* :func:`check_configuration` rejects a configuration outside the joint limits
  or with unnormalised coordinates of a continuous joint (Pinocchio stores a
  continuous joint as :math:`(\\cos\\theta, \\sin\\theta)`, ``nq = 2``,
  ``nv = 1``; a pair that is not on the unit circle is not a configuration).
* :func:`limit_violations` counts the joints outside their limits, for runs
  that report (rather than refuse) a joint leaving its range.

Only one-coordinate joints (revolute, prismatic: ``nq == nv == 1``) have limits
here; continuous joints, quaternion joints and unbounded (infinite) limits are
never "outside".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from .exceptions import InvalidInputError
from .input_checks import as_finite_vector

__all__ = [
    "LIMIT_TOLERANCE",
    "bounded_joints",
    "check_configuration",
    "limit_violations",
    "limits_key",
    "lock_joints",
    "set_joint_values",
]

#: Slack on the joint limits [rad or m], so that a limit value itself is inside.
LIMIT_TOLERANCE = 1e-9


def _joint_id(model: pin.Model, name: str, field: str) -> int:
    if not isinstance(name, str) or not model.existJointName(name):
        names = [n for n in model.names[1:]]
        raise InvalidInputError(field, name, f"a joint name of the model (one of {names})")
    return model.getJointId(name)


def set_joint_values(
    model: pin.Model, q, values: Mapping[str, float], field: str = "joints"
) -> np.ndarray:
    """A copy of ``q`` with the named one-DOF joints set to ``values`` [rad or m].

    A continuous joint (``nq = 2``) takes an angle and stores
    :math:`(\\cos\\theta, \\sin\\theta)`.

    Raises:
        InvalidInputError: unknown joint name, a joint with more than one
            degree of freedom, or a non-finite value.
    """
    q = np.array(q, dtype=float)
    for name, value in values.items():
        jid = _joint_id(model, name, f"{field}.{name}")
        j = model.joints[jid]
        try:
            x = float(value)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"{field}.{name}", value, "a number [rad or m]") from exc
        if not np.isfinite(x):
            raise InvalidInputError(f"{field}.{name}", value, "a finite number [rad or m]")
        if j.nv != 1 or j.nq not in (1, 2):
            raise InvalidInputError(
                f"{field}.{name}", value, "a joint with one degree of freedom", j.shortname()
            )
        if j.nq == 1:
            q[j.idx_q] = x
        else:
            q[j.idx_q : j.idx_q + 2] = (np.cos(x), np.sin(x))
    return q


def bounded_joints(model: pin.Model, idx_v: Sequence[int] | None = None):
    """``(idx_q, idx_v, lower, upper)`` of the one-coordinate joints with finite limits.

    Args:
        model: The model.
        idx_v: Restrict to joints whose velocity index is in this set (default all).
    """
    keep = None if idx_v is None else {int(i) for i in idx_v}
    iq, iv, lo, hi = [], [], [], []
    lower_all, upper_all = model.lowerPositionLimit, model.upperPositionLimit  # read once
    for j in model.joints[1:]:
        if j.nq != 1 or j.nv != 1 or (keep is not None and j.idx_v not in keep):
            continue
        lower = lower_all[j.idx_q]
        upper = upper_all[j.idx_q]
        if np.isfinite(lower) and np.isfinite(upper) and upper < 1e300:
            iq.append(j.idx_q)
            iv.append(j.idx_v)
            lo.append(lower)
            hi.append(upper)
    return (np.array(iq, dtype=int), np.array(iv, dtype=int), np.array(lo), np.array(hi))


def limits_key(model: pin.Model) -> tuple[bytes, ...]:
    """The joint limits (position, velocity, effort) as bytes: a memo's key where they are read.

    (:mod:`flexarm.system_cache`: limits may be edited in place, so an answer that reads
    them is asked afresh when they change.)
    """
    limits = (model.lowerPositionLimit, model.upperPositionLimit)
    return tuple(a.tobytes() for a in (*limits, model.velocityLimit, model.effortLimit))


def check_configuration(model: pin.Model, q, field: str = "q") -> np.ndarray:
    """Validate ``q``: shape, finiteness, unit-norm joint coordinates, joint limits.

    Raises:
        InvalidInputError: naming the first offending joint, its value and its
            limits (or the norm of its coordinates).
    """
    q = as_finite_vector(field, q, model.nq)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        name = model.names[jid]
        if j.nq == 2 and j.nv == 1:  # continuous: (cos, sin)
            c = q[j.idx_q : j.idx_q + 2]
            if abs(float(c @ c) - 1.0) > 1e-9:
                raise InvalidInputError(
                    f"{field}[{j.idx_q}:{j.idx_q + 2}]",
                    c,
                    f"unit-norm (cos, sin) coordinates of continuous joint {name!r}",
                    f"norm {np.linalg.norm(c):.12g}",
                )
        elif (j.nq == 7 and j.nv == 6) or (j.nq == 4 and j.nv == 3):  # free-flyer, spherical
            quat = q[j.idx_q + j.nq - 4 : j.idx_q + j.nq]
            if abs(float(quat @ quat) - 1.0) > 1e-9:
                raise InvalidInputError(
                    field, quat, f"a unit quaternion for joint {name!r}", "norm != 1"
                )
    iq, _, lo, hi = bounded_joints(model)
    bad = np.flatnonzero((q[iq] < lo - LIMIT_TOLERANCE) | (q[iq] > hi + LIMIT_TOLERANCE))
    if bad.size:
        k = bad[0]
        name = next(model.names[j] for j in range(1, model.njoints) if model.idx_qs[j] == iq[k])
        raise InvalidInputError(
            f"{field}[{iq[k]}]",
            float(q[iq[k]]),
            f"a value within the limits [{lo[k]:.6g}, {hi[k]:.6g}] of joint {name!r}",
        )
    return q


def limit_violations(model: pin.Model, q, idx_v: Sequence[int] | None = None, bounds=None):
    """Number of (bounded, one-coordinate) joints of ``q`` outside their limits.

    Args:
        model: The model.
        q: A configuration ``(nq,)``, or a stack of them ``(N, nq)`` (one joint
            lookup for the whole trajectory; the scenario counts once after its loop).
        idx_v: Count only the joints with these velocity indices (default all).
        bounds: :func:`bounded_joints` ``(model, idx_v)`` if already known (the
            scenario's, found once per system); then ``idx_v`` is not read.

    Returns:
        An ``int`` for one configuration, an ``(N,)`` integer array for a stack.
    """
    iq, _, lo, hi = bounded_joints(model, idx_v) if bounds is None else bounds
    x = np.asarray(q)[..., iq]
    out = (x < lo - LIMIT_TOLERANCE) | (x > hi + LIMIT_TOLERANCE)
    if x.ndim == 1:
        return int(np.count_nonzero(out))
    return np.count_nonzero(out, axis=-1)


def lock_joints(model: pin.Model, locked: Mapping[str, float], field: str = "locked") -> pin.Model:
    """A copy of ``model`` with the ``locked`` joints rigid at the given values.

    .. math::

        q_{\\text{reduced}} = q \\setminus \\{q_j : j \\in \\text{locked}\\}

    Uses ``pin.buildReducedModel``: each locked joint becomes a fixed joint at
    its value, the bodies it carries stay (their frames too), the gravity and
    the remaining joints' limits and armature are kept.

    Args:
        model: The full model.
        locked: Joint name to value [rad or m]; each value must lie within the
            joint's limits.
        field: Argument name for error messages.

    Raises:
        InvalidInputError: unknown joint, value out of its limits.
    """
    if not locked:
        return model
    q_ref = set_joint_values(model, pin.neutral(model), locked, field)
    ids = sorted(_joint_id(model, name, f"{field}.{name}") for name in locked)
    reduced_joint_names = set(locked)
    # Check the locked values against their own limits (others are not set).
    for name in reduced_joint_names:
        j = model.joints[model.getJointId(name)]
        if j.nq == 1:
            lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            if not lo - LIMIT_TOLERANCE <= q_ref[j.idx_q] <= hi + LIMIT_TOLERANCE:
                raise InvalidInputError(
                    f"{field}.{name}", float(q_ref[j.idx_q]), f"a value within [{lo:g}, {hi:g}]"
                )
    reduced = pin.buildReducedModel(model, ids, q_ref)
    reduced.gravity = model.gravity
    for jid in range(1, reduced.njoints):
        src = model.joints[model.getJointId(reduced.names[jid])]
        dst = reduced.joints[jid]
        reduced.armature[dst.idx_v : dst.idx_v + dst.nv] = model.armature[
            src.idx_v : src.idx_v + src.nv
        ]
    return reduced
