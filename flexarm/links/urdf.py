"""Link chains into yourdfpy links and joints, and the root link's mass.

The glue between :mod:`flexarm.links.chains` (what a link model is made of)
and :func:`flexarm.make_flexible` (which writes it into the URDF).
"""

from __future__ import annotations

import math

import numpy as np
import yourdfpy

from .bodies import Body

__all__ = ["keep_rest_on_root", "urdf_inertial", "urdf_joint", "urdf_link"]


def keep_rest_on_root(link, link_mass: float, elastic_mass: float, rod_share: Body | None):
    """The root keeps what is not elastic (scaled as in the paper model) plus the rod share."""
    rest = None
    rest_mass = link_mass - elastic_mass
    if rest_mass > 1e-12 * max(link_mass, 1.0):
        T = (
            np.asarray(link.inertial.origin, float)
            if link.inertial.origin is not None
            else np.eye(4)
        )
        inertia = np.asarray(link.inertial.inertia, float) * (rest_mass / link_mass)
        rest = Body(rest_mass, T[:3, 3].copy(), T[:3, :3] @ inertia @ T[:3, :3].T)
    body = rest
    if rod_share is not None and rod_share.mass > 0.0:
        body = rod_share if body is None else body + rod_share
    link.inertial = None if body is None else urdf_inertial(body)


def urdf_inertial(body: Body):
    """A yourdfpy inertial from a :class:`~flexarm.links.bodies.Body`."""
    T = np.eye(4)
    T[:3, 3] = body.com
    return yourdfpy.Inertial(
        origin=T, mass=body.mass, inertia=0.5 * (body.inertia + body.inertia.T)
    )


def urdf_link(ld):
    """A yourdfpy link from a :class:`~flexarm.links.chains.LinkDef`."""
    if ld.body is None or ld.body.mass <= 0.0:
        return yourdfpy.Link(name=ld.name)
    return yourdfpy.Link(name=ld.name, inertial=urdf_inertial(ld.body))


def urdf_joint(jd, length: float):
    """A yourdfpy joint from a :class:`~flexarm.links.chains.JointDef` (limits: ±length, ±π/2)."""
    if jd.type == "fixed":
        return yourdfpy.Joint(
            name=jd.name, type="fixed", parent=jd.parent, child=jd.child, origin=jd.origin
        )
    bound = length if jd.type == "prismatic" else 0.5 * math.pi
    return yourdfpy.Joint(
        name=jd.name,
        type=jd.type,
        parent=jd.parent,
        child=jd.child,
        origin=jd.origin,
        axis=np.asarray(jd.axis, float),
        limit=yourdfpy.Limit(effort=1e6, velocity=1e3, lower=-bound, upper=bound),
    )
