"""Link models: the passive joints, bodies and springs that replace an elastic part.

Each model below turns one :class:`~flexarm.spec.FlexibleLinkSpec` into a
:class:`LinkChain`, an inspectable description that :func:`flexarm.make_flexible`
writes into the URDF. The elastic part runs from its root
:math:`p_r = p_t - l\\,d` to its tip :math:`p_t` along the link direction
:math:`d` (the line from the link frame to the split point); :math:`b_i` are the
bending (deflection) directions and :math:`r_i = d \\times b_i` the axes about
which a positive deflection along :math:`b_i` turns the tip. The rod of mass
:math:`m_r = \\rho A l` is uniform; the rest of the link's ``mass`` is a point
mass :math:`m_p` at the tip.

``"paper"`` (Fig. 5) is built by :mod:`flexarm.urdf_swap` itself and is not
described here. The other models:

``"beam"``
    Two coordinates per link, as the paper, but the tip turns with its
    deflection as a cantilever under a tip force does,
    :math:`\\varphi = 3\\delta/(2l)`. That is exactly the kinematics of a
    revolute pivot at :math:`l/3` from the root (pseudo-rigid-body model): the
    tip, at :math:`2l/3` from the pivot, moves :math:`\\delta = \\tfrac{2l}{3}\\psi`
    and turns :math:`\\psi` to first order. The pivot springs have
    :math:`k_\\psi = 4EI/(3l)` [N m/rad], which gives the tip-force stiffness
    :math:`3EI/l^3`. *Decision:* the issue suggested Pinocchio mimic joints for
    the same coupling, but ``computeAllTerms``, ``aba`` and
    ``constraintDynamics`` refuse mimic joints, so the pivot (two plain
    revolute joints) is used. Mass: Rayleigh's :math:`\\tfrac{33}{140} m_r` with
    :math:`m_p` at the tip.
``"beam2"``
    Four coordinates per link: in each bending plane a deflection (prismatic)
    and a slope (revolute about :math:`r_i`) at the tip, with the full 2×2
    cantilever stiffness, the inverse of the tip compliance:

    .. math::

        K_i = \\begin{bmatrix} l^3/3EI & l^2/2EI \\\\ l^2/2EI & l/EI \\end{bmatrix}^{-1}
            = EI\\begin{bmatrix} 12/l^3 & -6/l^2 \\\\ -6/l^2 & 4/l \\end{bmatrix}.

    Mass: the consistent mass of one Hermite beam element, which is exactly a
    rigid body on the tip: :math:`\\tfrac{156}{420} m_r` at
    :math:`\\tfrac{22}{156} l` inboard of the tip with rotary inertia
    :math:`m_r l^2(\\tfrac{4}{420} - \\tfrac{22^2}{420\\cdot156})`. (Rayleigh's
    point share would leave the slopes without inertia.)
``"precise"``
    ``segments`` = N rigid segments: joints at :math:`x_k = (k+\\tfrac12)l/N`
    from the root, each bending about :math:`r_1`, :math:`r_2` and twisting
    about :math:`d` (three revolute springs :math:`EI_1 N/l`, :math:`EI_2 N/l`,
    :math:`GJ N/l`), half segments at both ends. The rod's mass and rotary
    inertia are distributed over the segments, :math:`m_p` sits at the tip. The
    midpoint placement makes the tip compliance converge as :math:`1/(4N^2)`
    and the twist and tip-moment compliances exact for every N.

``"beam2c"`` (:mod:`flexarm.links.chord`)
    ``beam2``'s stiffness on a chord (a revolute joint at the elastic root and a
    slope joint at the tip), with a rod-mass split that keeps the element's
    root–tip mass coupling.

``torsion = true`` adds a twist joint about :math:`d` at the tip to ``beam``,
``beam2`` and ``beam2c`` (:mod:`flexarm.links.twist`: :math:`GJ/l`, a third of
the rod's polar inertia on the tip).

In every model the part of the rod that is not moved to the tip stays on the
rigid root as one body chosen so that the undeformed link keeps exactly the
rod's mass, centre of mass and inertia. Structural damping is stiffness
proportional, :math:`C = \\beta K` with :math:`\\beta = 2\\zeta/\\omega_1`, so the
link's first clamped bending mode (exact Euler–Bernoulli frequency, torsion:
first torsion mode) has damping ratio ``damping_ratio``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidSpecError
from ..spec import TORSION_MODELS, FlexibleLinkSpec, rod_heavier_detail
from .beam_theory import cantilever_first_frequency, cantilever_first_torsion_frequency
from .bodies import Body, point_mass, uniform_rod
from .parts import CouplingDef, JointDef, LinkChain, LinkDef, SpringDef

__all__ = [
    "RAYLEIGH_TIP_SHARE",
    "CouplingDef",
    "JointDef",
    "LinkChain",
    "LinkDef",
    "LinkGeometry",
    "SpringDef",
    "build_chain",
    "link_geometry",
]

#: Share of a uniform cantilever's mass that its first (static) mode puts at the tip.
RAYLEIGH_TIP_SHARE = 33.0 / 140.0

#: Limit of a passive revolute spring joint [rad]; the URDF needs one.
_REVOLUTE_LIMIT = 0.5 * math.pi


@dataclass(frozen=True, eq=False)
class LinkGeometry:
    """Where the elastic part of a link lies, in the link frame.

    Attributes:
        length: Elastic length :math:`l` [m].
        tip: Tip of the elastic part :math:`p_t` [m].
        direction: Unit link direction :math:`d`.
        bend: The two unit deflection directions :math:`b_i`, ``(2, 3)``.
        labels: Their names (``"y"``, ``"z"``, ...), used in joint names.
    """

    length: float
    tip: np.ndarray
    direction: np.ndarray
    bend: np.ndarray
    labels: tuple[str, str]

    @property
    def root(self) -> np.ndarray:
        """Root of the elastic part :math:`p_t - l d` [m]."""
        return self.tip - self.length * self.direction

    @property
    def rot(self) -> np.ndarray:
        """Rotation axes :math:`r_i = d \\times b_i`, ``(2, 3)``."""
        return np.array([np.cross(self.direction, b) for b in self.bend])


def link_geometry(spec: FlexibleLinkSpec, tip, axes: tuple[str, str], vectors) -> LinkGeometry:
    """The :class:`LinkGeometry` of ``spec`` with its tip at ``tip`` [m].

    Args:
        spec: The link.
        tip: Tip of the elastic part in the link frame [m].
        axes: The two deflection axis names.
        vectors: Mapping from axis name to unit vector.
    """
    tip = np.asarray(tip, float)
    dist = float(np.linalg.norm(tip))
    if dist < 1e-9:
        raise InvalidSpecError(
            "tip", tuple(tip), "a split point away from the link frame origin (it sets d)"
        )
    d = tip / dist
    bend = []
    for a in axes:
        e = np.asarray(vectors[a], float)
        b = e - (e @ d) * d
        bend.append(b / np.linalg.norm(b))
    return LinkGeometry(spec.length, tip, d, np.array(bend), tuple(axes))


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _omega_bending(spec: FlexibleLinkSpec, EI: float, tip_point_mass: float) -> float:
    hz = cantilever_first_frequency(EI, spec.rod_mass_per_length, spec.length, tip_point_mass)
    return 2.0 * math.pi * hz


def build_chain(spec: FlexibleLinkSpec, geom: LinkGeometry, elastic_mass: float) -> LinkChain:
    """The :class:`LinkChain` of a ``beam``, ``beam2`` or ``precise`` link.

    Args:
        spec: The link (its ``model`` selects the builder).
        geom: Where its elastic part lies.
        elastic_mass: Mass of the elastic part, rod plus tip point mass [kg].

    Raises:
        InvalidSpecError: the rod is heavier than ``elastic_mass``, or the model
            is ``paper`` (built by :mod:`flexarm.urdf_swap`).
    """
    m_rod = spec.rod_mass
    m_point = elastic_mass - m_rod
    if m_point < -1e-12 * max(elastic_mass, 1.0):
        raise InvalidSpecError(
            "mass",
            elastic_mass,
            f"at least the rod's own mass {m_rod:.6g} kg [kg]",
            rod_heavier_detail(spec.link),
        )
    m_point = max(m_point, 0.0)
    from .chord import beam2c

    builders = {"beam": _beam, "beam2": _beam2, "beam2c": beam2c, "precise": _precise}
    if spec.model not in builders:
        raise InvalidSpecError("model", spec.model, f"one of {', '.join(builders)} here")
    radius = spec.inertia_radius  # d/2, or sqrt(d^2 + d_i^2)/2 of a tube (flexarm.rod_section)
    rod = uniform_rod(m_rod, geom.root, geom.direction, spec.length, radius)
    EIs = (spec.EI_y, spec.EI_z)
    betas = []
    for EI in EIs:
        omega = _omega_bending(spec, EI, m_point)
        betas.append(2.0 * spec.damping_ratio / omega)
    chain = builders[spec.model](spec, geom, rod, m_point, radius, EIs, betas)
    if spec.torsion and spec.model in TORSION_MODELS:
        from .twist import with_twist

        chain = with_twist(spec, geom, chain, rod)
    return chain


def _beam(spec, geom, rod, m_point, radius, EIs, betas) -> LinkChain:
    l, name = spec.length, spec.link
    m_tip_share = RAYLEIGH_TIP_SHARE * rod.mass
    root_body = rod - point_mass(m_tip_share, geom.tip)
    pivot = geom.root + (l / 3.0) * geom.direction
    j_names = [f"{name}_flex_{a}" for a in geom.labels]
    l_names = [f"{n}_link" for n in j_names]
    tip = f"{name}_tip"
    links = (
        LinkDef(l_names[0], None),
        LinkDef(l_names[1], None),
        LinkDef(tip, point_mass(m_point + m_tip_share, np.zeros(3))),
    )
    joints = (
        JointDef(j_names[0], "revolute", name, l_names[0], _translation(pivot), geom.rot[0]),
        JointDef(j_names[1], "revolute", l_names[0], l_names[1], np.eye(4), geom.rot[1]),
        JointDef(
            f"{tip}_joint", "fixed", l_names[1], tip, _translation(2.0 * l / 3.0 * geom.direction)
        ),
    )
    springs = tuple(
        SpringDef(j, a, 4.0 * EI / (3.0 * l), beta * 4.0 * EI / (3.0 * l))
        for j, a, EI, beta in zip(j_names, geom.labels, EIs, betas, strict=True)
    )
    return LinkChain(links, joints, springs, (), root_body, tip)


def _beam2(spec, geom, rod, m_point, radius, EIs, betas) -> LinkChain:
    l, name, d = spec.length, spec.link, geom.direction
    m_r = rod.mass
    m_c = 156.0 / 420.0 * m_r
    J_c = m_r * l**2 * (4.0 / 420.0 - 22.0**2 / (420.0 * 156.0))
    dd = np.outer(d, d)
    share = Body(
        m_c, geom.tip - 22.0 / 156.0 * l * d, J_c * (np.eye(3) - dd) + 0.5 * m_c * radius**2 * dd
    )
    root_body = rod - share
    tip_body = share.transformed(np.eye(3), -geom.tip) + point_mass(m_point, np.zeros(3))
    defl = [f"{name}_flex_{a}" for a in geom.labels]
    slope = [f"{name}_slope_{a}" for a in geom.labels]
    tip = f"{name}_tip"
    chain_j = [*defl, *slope]
    chain_l = [f"{j}_link" for j in chain_j[:3]] + [tip]
    types = ("prismatic", "prismatic", "revolute", "revolute")
    axes = (geom.bend[0], geom.bend[1], geom.rot[0], geom.rot[1])
    links = (*(LinkDef(n, None) for n in chain_l[:3]), LinkDef(tip, tip_body))
    parents = [name, *chain_l[:3]]
    joints = tuple(
        JointDef(j, t, p, c, _translation(geom.tip) if i == 0 else np.eye(4), ax)
        for i, (j, t, p, c, ax) in enumerate(
            zip(chain_j, types, parents, chain_l, axes, strict=True)
        )
    )
    springs, couplings = [], []
    for i, (EI, beta) in enumerate(zip(EIs, betas, strict=True)):
        k_dd, k_ds, k_ss = 12.0 * EI / l**3, -6.0 * EI / l**2, 4.0 * EI / l
        springs.append(SpringDef(defl[i], geom.labels[i], k_dd, beta * k_dd))
        springs.append(SpringDef(slope[i], f"slope_{geom.labels[i]}", k_ss, beta * k_ss))
        couplings.append(CouplingDef(defl[i], slope[i], k_ds, beta * k_ds))
    order = {j: n for n, j in enumerate(chain_j)}
    springs.sort(key=lambda s: order[s.joint])
    return LinkChain(links, joints, tuple(springs), tuple(couplings), root_body, tip)


def _precise(spec, geom, rod, m_point, radius, EIs, betas) -> LinkChain:
    l, name, d = spec.length, spec.link, geom.direction
    n = spec.segments
    a = l / n
    rho_a = spec.rod_mass_per_length
    # The rod piece before the first joint stays on the root.
    root_body = uniform_rod(rho_a * 0.5 * a, geom.root, d, 0.5 * a, radius)
    omega_t = (
        2.0
        * math.pi
        * cantilever_first_torsion_frequency(spec.torsional_stiffness, rho_a * radius**2 / 2.0, l)
    )
    beta_t = 2.0 * spec.damping_ratio / omega_t
    k_bend = [EI / a for EI in EIs]
    k_twist = spec.torsional_stiffness / a
    links, joints, springs = [], [], []
    parent, origin = name, _translation(geom.root + 0.5 * a * d)
    for k in range(n):
        seg_len = a if k < n - 1 else 0.5 * a
        j_names = [f"{name}_seg{k}_bend_{lab}" for lab in geom.labels] + [f"{name}_seg{k}_twist"]
        l_names = [f"{j_names[0]}_link", f"{j_names[1]}_link", f"{name}_seg{k}"]
        body = uniform_rod(rho_a * seg_len, np.zeros(3), d, seg_len, radius)
        links += [LinkDef(l_names[0], None), LinkDef(l_names[1], None), LinkDef(l_names[2], body)]
        axes = (geom.rot[0], geom.rot[1], d)
        for i, (j, c, ax) in enumerate(zip(j_names, l_names, axes, strict=True)):
            joints.append(JointDef(j, "revolute", parent, c, origin if i == 0 else np.eye(4), ax))
            parent = c
        for i in range(2):
            springs.append(
                SpringDef(j_names[i], f"bend_{geom.labels[i]}", k_bend[i], betas[i] * k_bend[i])
            )
        springs.append(SpringDef(j_names[2], "twist", k_twist, beta_t * k_twist))
        origin = _translation(seg_len * d)
    tip = f"{name}_tip"
    links.append(LinkDef(tip, point_mass(m_point, np.zeros(3))))
    joints.append(JointDef(f"{tip}_joint", "fixed", parent, tip, origin))
    return LinkChain(tuple(links), tuple(joints), tuple(springs), (), root_body, tip)
