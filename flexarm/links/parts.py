"""What a link model is made of: new links, joints, springs and couplings (:class:`LinkChain`).

The builders of :mod:`flexarm.links.chains`, :mod:`flexarm.links.chord` and
:mod:`flexarm.links.twist` return these; :func:`flexarm.make_flexible` writes
them into the URDF (:mod:`flexarm.links.urdf`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bodies import Body

__all__ = ["CouplingDef", "JointDef", "LinkChain", "LinkDef", "SpringDef"]


@dataclass(frozen=True, eq=False)
class LinkDef:
    """A new link. ``body`` is in the link's own frame (``None``: massless)."""

    name: str
    body: Body | None


@dataclass(frozen=True, eq=False)
class JointDef:
    """A new joint. ``origin`` is ``transform_child_to_parent`` (4×4)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray | None = None


@dataclass(frozen=True)
class SpringDef:
    """A spring on one passive joint: stiffness [N/m or N m/rad], damping [N s/m or N m s/rad]."""

    joint: str
    axis: str
    stiffness: float
    damping: float


@dataclass(frozen=True)
class CouplingDef:
    """An off-diagonal stiffness/damping entry between two spring joints (symmetric)."""

    joint_a: str
    joint_b: str
    stiffness: float
    damping: float


@dataclass(frozen=True, eq=False)
class LinkChain:
    """What replaces one elastic part.

    Attributes:
        links: New links, in the order they are written.
        joints: New joints; the first one's parent is the flexible link.
        springs: One per passive joint.
        couplings: Off-diagonal stiffness entries (``beam2``).
        root_body: Rod share kept on the rigid root link (link frame), or ``None``.
        tip_link: Name of the link at the elastic tip (frame at :math:`p_t`, the
            root link's orientation); the original child joint attaches there.
    """

    links: tuple[LinkDef, ...]
    joints: tuple[JointDef, ...]
    springs: tuple[SpringDef, ...]
    couplings: tuple[CouplingDef, ...]
    root_body: Body | None
    tip_link: str
