"""The springs of a flexible model located in Pinocchio's vectors: stiffness, damping, actuation.

:func:`spring_layout` reads the ``<flexarm>`` element's spring and coupling
records (:mod:`flexarm.flexarm_element`) against a Pinocchio model: every
spring joint a passive one-coordinate prismatic or revolute joint between its
link and the link's tip, the stiffness :math:`K` and damping :math:`C` matrices
(non-zero on the deflection block, positive semi-definite), the partition of
:math:`q = [\\theta; e]` (eq. 8) and the actuation matrix :math:`L`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import URDFError
from .flexarm_element import CouplingRecord, SpringRecord

__all__ = ["Spring", "SpringLayout", "spring_layout"]


@dataclass(frozen=True)
class Spring(SpringRecord):
    """A lumped spring of the model, located in Pinocchio's vectors.

    The fields of :class:`~flexarm.urdf_swap.SpringRecord` (joint, link, axis,
    stiffness [N/m] or [N m/rad], damping [N s/m] or [N m s/rad], rest [m] or
    [rad]) plus:

    Attributes:
        idx_q: Index of the deflection in ``q``.
        idx_v: Index of the deflection rate in ``v``.
    """

    idx_q: int
    idx_v: int


class SpringLayout(NamedTuple):
    """The springs of a model and the matrices they make (:func:`spring_layout`).

    Attributes:
        springs: The springs in Pinocchio joint order.
        theta_idx_v: Indices in ``v`` of the actuated joints :math:`\\theta`.
        e_idx_v: Indices in ``v`` of the deflections :math:`e`.
        e_idx_q: Indices in ``q`` of the deflections.
        K: Stiffness ``(nv, nv)`` [N/m, N m/rad].
        C: Structural damping ``(nv, nv)`` [N s/m, N m s/rad].
        L: Actuation matrix ``(nv, n_theta)``.
        e_rest: Rest deflections, ``e_idx_q`` order [m, rad].
    """

    springs: tuple[Spring, ...]
    theta_idx_v: np.ndarray
    e_idx_v: np.ndarray
    e_idx_q: np.ndarray
    K: np.ndarray
    C: np.ndarray
    L: np.ndarray
    e_rest: np.ndarray


def spring_layout(
    model: pin.Model, records: Sequence[SpringRecord], couplings: Sequence[CouplingRecord] = ()
) -> SpringLayout:
    """Locate the spring records in ``model`` and assemble :math:`K`, :math:`C`, :math:`L`.

    Raises:
        URDFError: a spring joint that is missing, not a passive one-coordinate
            prismatic or revolute joint between its link and the link's tip, a
            coupling of a joint that is no spring, or springs whose stiffness or
            damping matrix is not positive semi-definite.
    """
    springs = _located_springs(model, records)
    e_idx_v = np.array([s.idx_v for s in springs], dtype=int)
    e_idx_q = np.array([s.idx_q for s in springs], dtype=int)
    theta = np.setdiff1d(np.arange(model.nv), e_idx_v)
    K, C = _spring_matrices(model.nv, springs, couplings)
    _check_semidefinite(K, C, e_idx_v)
    L = np.zeros((model.nv, theta.size))
    L[theta, np.arange(theta.size)] = 1.0
    rest = np.array([s.rest for s in springs])
    return SpringLayout(tuple(springs), theta, e_idx_v, e_idx_q, K, C, L, rest)


def _located_springs(model: pin.Model, records: Sequence[SpringRecord]) -> list[Spring]:
    """Each record as a :class:`Spring` with its ``q``/``v`` indices, in joint order."""
    springs = []
    for r in records:
        if not model.existJointName(r.joint):
            raise URDFError(f"spring joint {r.joint!r} is not a joint of the model")
        j = model.joints[model.getJointId(r.joint)]
        kind = j.shortname()
        passive = _passive_joints(model, r.link)
        if (
            j.nv != 1
            or j.nq != 1
            or not kind.startswith(("JointModelP", "JointModelR"))
            or (passive is not None and r.joint not in passive)
        ):
            raise URDFError(
                f"spring joint {r.joint!r} must be a passive prismatic or revolute joint "
                f"between link {r.link!r} and {r.link}_tip, is {kind}"
            )
        springs.append(
            Spring(r.joint, r.link, r.axis, r.stiffness, r.damping, r.rest, j.idx_q, j.idx_v)
        )
    springs.sort(key=lambda s: s.idx_v)
    return springs


def _spring_matrices(nv: int, springs: Sequence[Spring], couplings: Sequence[CouplingRecord]):
    """:math:`K` and :math:`C` ``(nv, nv)``: each spring's diagonal and each coupling's pair."""
    K = np.zeros((nv, nv))
    C = np.zeros((nv, nv))
    for s in springs:
        K[s.idx_v, s.idx_v] = s.stiffness
        C[s.idx_v, s.idx_v] = s.damping
    by_joint = {s.joint: s for s in springs}
    for c in couplings:
        missing = [j for j in c.joints if j not in by_joint]
        if missing:
            raise URDFError(f"coupling joint {missing[0]!r} is not a spring joint")
        a, b = (by_joint[j].idx_v for j in c.joints)
        K[a, b] = K[b, a] = c.stiffness
        C[a, b] = C[b, a] = c.damping
    return K, C


def _check_semidefinite(K: np.ndarray, C: np.ndarray, e_idx_v: np.ndarray) -> None:
    """Refuse spring data whose ``K_ee`` or ``C_ee`` is not positive semi-definite.

    Such springs (a coupling larger than the diagonal) would feed energy into
    the arm. Tolerance: 1e-9 of the block's largest entry times its size (the
    rounding of the written decimals and of the eigenvalue solver).
    """
    for name, matrix in (("stiffness", K), ("damping", C)):
        block = matrix[np.ix_(e_idx_v, e_idx_v)]
        if block.size == 0:
            continue
        low = float(np.linalg.eigvalsh(block)[0])
        if low < -1e-9 * block.shape[0] * float(np.max(np.abs(block))):
            raise URDFError(
                f"<flexarm> {name} matrix of the springs is not positive semi-definite "
                f"(smallest eigenvalue {low:.4g}): check the <spring> and <coupling> values"
            )


def _passive_joints(model: pin.Model, link: str) -> set[str] | None:
    """Names of the joints between a flexible link and its tip (``None``: unknown)."""
    tip = f"{link}_tip"
    if not link or not model.existBodyName(tip) or not model.existBodyName(link):
        return None
    root = model.frames[model.getBodyId(link)].parentJoint
    j = model.frames[model.getBodyId(tip)].parentJoint
    out = set()
    while j > root:
        out.add(model.names[j])
        j = model.parents[j]
    return out if j == root else None
