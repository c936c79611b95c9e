"""The twist coordinate of the lumped link models (``torsion = true``).

A ``beam``, ``beam2`` or ``beam2c`` link (:mod:`flexarm.links.chains`) gets one
more passive revolute joint, about the link axis :math:`d` at the elastic tip,
between the last bending joint and the tip link, so that the tip link and the
whole outboard arm turn about the link axis. A tip torque :math:`T` twists the
clamped rod by :math:`Tl/GJ`, so the joint carries the stiffness

.. math::

    k_\\varphi = \\frac{GJ}{l} \\quad [\\mathrm{N\\,m/rad}],

exact in statics for every load the outboard arm puts on it. Its inertia: the
outboard arm (whatever the URDF hangs there) plus the rod's share. The rod
twists as :math:`\\varphi(x) = \\varphi_t\\,x/l` under a tip torque, whose
kinetic energy :math:`\\tfrac12\\int_0^l \\rho I_p (x/l)^2\\,dx\\,\\dot\\varphi_t^2`
puts :data:`RAYLEIGH_TWIST_SHARE` :math:`= 1/3` of the rod's polar inertia
:math:`\\rho I_p l` on the tip (Rayleigh); the root keeps the other 2/3 so
that the undeformed link keeps the rod's inertia. The share is a disk's (half
of it about each transverse axis: a body with polar inertia only breaks the
triangle inequality of principal moments; the transverse half is of the order
of the section's rotary inertia, :math:`(r/l)^2` of the bending inertia). Bodies on the axis (the tip
point mass, the rod shares of the bending models) add no inertia about it.
Damping: :math:`c = \\beta k_\\varphi`, :math:`\\beta = 2\\zeta/\\omega_t` with the
clamped rod's first torsion frequency (no tip inertia), as ``precise`` does.
"""

from __future__ import annotations

import math

import numpy as np

from .beam_theory import shaft_torsion_frequency
from .bodies import Body
from .parts import JointDef, LinkChain, LinkDef, SpringDef

__all__ = ["RAYLEIGH_TWIST_SHARE", "with_twist"]

#: Share of a clamped rod's polar inertia that its static twist (linear in x) puts at the tip.
RAYLEIGH_TWIST_SHARE = 1.0 / 3.0


def with_twist(spec, geom, chain: LinkChain, rod: Body) -> LinkChain:
    """``chain`` with a twist joint about :math:`d` between its last joint's link and the tip.

    The tip link moves, with the outboard arm, on a passive revolute joint about
    the link axis at the elastic tip, stiffness :math:`GJ/l`; the tip body gains
    :data:`RAYLEIGH_TWIST_SHARE` of the rod's polar inertia (the rod's own polar
    inertia in the tip body of ``beam2`` is replaced by it) and the root keeps the
    rest. The tip (and every outboard point on the axis) keeps its position.
    """
    l, d = spec.length, geom.direction
    dd = np.outer(d, d)
    polar = float(d @ rod.inertia @ d)  # rho I_p l [kg m^2]
    *links, tip = chain.links
    *joints, last = chain.joints
    # The tip body's own polar inertia about d (beam2's share has some): set it to the twist share.
    own = float(d @ tip.body.inertia @ d)
    # As a disk (half of it about each transverse axis), so that the tip body stays realisable.
    delta = RAYLEIGH_TWIST_SHARE * polar - own
    share = Body(0.0, tip.body.com, delta * (dd + 0.5 * (np.eye(3) - dd)))
    tip_body = tip.body + share
    root_body = chain.root_body - Body(0.0, geom.tip, share.inertia)
    name = f"{spec.link}_twist"
    if last.type == "fixed":  # beam: the fixed tip joint becomes the twist joint
        twist = JointDef(name, "revolute", last.parent, last.child, last.origin, d)
        new_links = (*links, LinkDef(tip.name, tip_body))
    else:  # beam2: the last slope joint now ends on an intermediate link
        mid = f"{last.name}_link"
        joints.append(JointDef(last.name, last.type, last.parent, mid, last.origin, last.axis))
        twist = JointDef(name, "revolute", mid, tip.name, np.eye(4), d)
        new_links = (*links, LinkDef(mid, None), LinkDef(tip.name, tip_body))
    omega_t = 2.0 * math.pi * shaft_torsion_frequency(spec.torsional_stiffness, polar / l, l, 0.0)
    k_t = spec.torsional_stiffness / l
    spring = SpringDef(name, "twist", k_t, 2.0 * spec.damping_ratio / omega_t * k_t)
    return LinkChain(
        new_links,
        (*joints, twist),
        (*chain.springs, spring),
        chain.couplings,
        root_body,
        chain.tip_link,
    )
