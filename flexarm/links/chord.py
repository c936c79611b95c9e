"""``beam2c``: ``beam2``'s 2×2 tip stiffness on a chord, with the element mass's root coupling.

``beam2`` (:mod:`flexarm.links.chains`) puts the consistent mass of one Hermite
element on a rigid body at the tip. That body reproduces the element's tip–tip
block exactly, but a rigid body moving with the tip couples to the link's
root motion by its own mass: :math:`\\tfrac{156}{420} m_r` where the element
couples the tip deflection to a root translation by
:math:`\\int_0^l \\rho A\\,N_1\\,dx = \\tfrac12 m_r` (the root–tip entry
:math:`\\tfrac{54}{420} m_r` of the element mass is missing). On the ADAM arm,
straight and joints locked, this costs -8.5 % on the second frequency (one
Hermite element per link with its full consistent mass: +0.28 %;
``docs/torsion.md``).

``beam2c`` has the same four coordinates per link, placed differently: per
bending plane a revolute joint :math:`\\psi` about :math:`r_i` at the *root* of
the elastic part (the chord, so the tip deflects :math:`\\delta = l\\psi`) and a
revolute slope joint :math:`\\varphi` at the tip (tip slope :math:`\\psi+\\varphi`).
In these coordinates the cantilever's tip stiffness
:math:`EI[[12/l^3, -6/l^2], [-6/l^2, 4/l]]` in :math:`(\\delta, \\psi+\\varphi)` is

.. math::

    K_i = \\frac{EI}{l}\\begin{bmatrix} 4 & -2 \\\\ -2 & 4 \\end{bmatrix}

(the element's end rotations relative to the chord). A body on the chord at
:math:`\\xi l` moves by :math:`(1-\\xi) w_r + \\xi w_t`, so it couples root and
tip by :math:`m\\xi(1-\\xi)` and the tip with itself by :math:`m\\xi^2`: unlike a
tip body, the two differ. The rod's mass is split into a chord point mass
:math:`m_c` at :math:`\\xi l` and a tip point mass :math:`m_t` at :math:`a`
inboard of the tip, chosen so that the element's tip–tip block and its
translational root–tip entry are exact:

.. math::

    m_c\\xi^2 + m_t = \\tfrac{156}{420} m_r,\\quad m_c\\xi(1-\\xi) = \\tfrac{54}{420} m_r,\\quad
    m_t a = \\tfrac{22}{420} m_r l,\\quad m_t a^2 = \\tfrac{4}{420} m_r l^2,

that is :math:`m_t = \\tfrac{121}{420} m_r`, :math:`a = \\tfrac{2}{11} l`,
:math:`\\xi = \\tfrac{35}{89}`, :math:`m_c = \\tfrac{89^2}{420\\cdot 35} m_r`
(the rest, :math:`0.173\\,m_r`, stays on the root, which keeps the undeformed
link's rod inertia exact). The three entries that couple the root's *rotation*
to the tip (:math:`\\tfrac{13}{420}`, :math:`-\\tfrac{13}{420}`,
:math:`-\\tfrac{3}{420}`) stay zero: no rigid body of this chain moves with both.
Each share carries its part of the section's rotary and polar inertia.
"""

from __future__ import annotations

import numpy as np

from .bodies import Body, point_mass
from .parts import CouplingDef, JointDef, LinkChain, LinkDef, SpringDef

__all__ = ["CHORD_POSITION", "CHORD_SHARE", "TIP_OFFSET", "TIP_SHARE", "beam2c"]

#: Share of the rod's mass at the tip body [-] (121/420).
TIP_SHARE = 121.0 / 420.0
#: Inboard offset of the tip body, as a fraction of the elastic length [-] (2/11).
TIP_OFFSET = 2.0 / 11.0
#: Position of the chord body from the root, as a fraction of the elastic length [-] (35/89).
CHORD_POSITION = 35.0 / 89.0
#: Share of the rod's mass at the chord body [-] (89^2 / (420 * 35)).
CHORD_SHARE = 89.0**2 / (420.0 * 35.0)


def _section_body(mass: float, position, d: np.ndarray, radius: float) -> Body:
    """A point share of a round rod with its part of the section's rotary and polar inertia."""
    dd = np.outer(d, d)
    inertia = mass * radius**2 * (0.25 * (np.eye(3) - dd) + 0.5 * dd)
    return Body(float(mass), np.asarray(position, float), inertia)


def beam2c(spec, geom, rod, m_point, radius, EIs, betas) -> LinkChain:
    """The :class:`~flexarm.links.chains.LinkChain` of a ``beam2c`` link (module docstring)."""
    l, name, d = spec.length, spec.link, geom.direction
    m_r = rod.mass
    # Chord frame at the root of the elastic part; tip frame at the tip (root orientation).
    chord_body = _section_body(CHORD_SHARE * m_r, CHORD_POSITION * l * d, d, radius)
    tip_share = _section_body(TIP_SHARE * m_r, -TIP_OFFSET * l * d, d, radius)
    root_body = (
        rod
        - chord_body.transformed(np.eye(3), geom.root)
        - tip_share.transformed(np.eye(3), geom.tip)
    )
    tip_body = tip_share + point_mass(m_point, np.zeros(3))
    chord = [f"{name}_chord_{a}" for a in geom.labels]
    slope = [f"{name}_slope_{a}" for a in geom.labels]
    tip = f"{name}_tip"
    root_T = np.eye(4)
    root_T[:3, 3] = geom.root
    along = np.eye(4)
    along[:3, 3] = l * d
    links = (
        LinkDef(f"{chord[0]}_link", None),
        LinkDef(f"{chord[1]}_link", chord_body),
        LinkDef(f"{slope[0]}_link", None),
        LinkDef(tip, tip_body),
    )
    parents = [name, *(ld.name for ld in links[:3])]
    origins = (root_T, np.eye(4), along, np.eye(4))
    axes = (geom.rot[0], geom.rot[1], geom.rot[0], geom.rot[1])
    joints = tuple(
        JointDef(j, "revolute", p, c.name, o, ax)
        for j, p, c, o, ax in zip([*chord, *slope], parents, links, origins, axes, strict=True)
    )
    springs, couplings = [], []
    for i, (EI, beta) in enumerate(zip(EIs, betas, strict=True)):
        k, k_c = 4.0 * EI / l, -2.0 * EI / l
        springs.append(SpringDef(chord[i], f"chord_{geom.labels[i]}", k, beta * k))
        springs.append(SpringDef(slope[i], f"slope_{geom.labels[i]}", k, beta * k))
        couplings.append(CouplingDef(chord[i], slope[i], k_c, beta * k_c))
    order = {j: n for n, j in enumerate([*chord, *slope])}
    springs.sort(key=lambda s: order[s.joint])
    return LinkChain(links, joints, tuple(springs), tuple(couplings), root_body, tip)
