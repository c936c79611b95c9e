"""Rigid-body mass properties used to distribute a rod's mass over link bodies.

A :class:`Body` is a mass, a centre of mass and a rotational inertia about it,
all in one frame. Bodies add (merge) and subtract (what remains of a total once
a part has been moved elsewhere), which is how the link models keep the
undeformed link's rigid-body inertia exact while they move a share of the rod
to its tip (:mod:`flexarm.links.chains`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidSpecError

__all__ = ["Body", "point_mass", "uniform_rod"]


@dataclass(frozen=True, eq=False)
class Body:
    """Mass properties in one frame.

    Attributes:
        mass: Mass [kg].
        com: Centre of mass ``(3,)`` [m].
        inertia: Rotational inertia about the centre of mass ``(3, 3)`` [kg m^2].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def about(self, point) -> np.ndarray:
        """Rotational inertia about ``point`` (parallel-axis theorem) [kg m^2]."""
        r = self.com - np.asarray(point, float)
        return self.inertia + self.mass * (float(r @ r) * np.eye(3) - np.outer(r, r))

    def __add__(self, other: Body) -> Body:
        m = self.mass + other.mass
        if m <= 0.0:
            return Body(0.0, np.zeros(3), np.zeros((3, 3)))
        c = (self.mass * self.com + other.mass * other.com) / m
        return Body(m, c, self.about(c) + other.about(c))

    def __sub__(self, other: Body) -> Body:
        m = self.mass - other.mass
        if m < -1e-12 * max(self.mass, 1.0):
            raise InvalidSpecError("mass", other.mass, f"at most {self.mass} kg to move")
        if m <= 1e-12 * max(self.mass, 1.0):
            return Body(0.0, np.zeros(3), np.zeros((3, 3)))
        c = (self.mass * self.com - other.mass * other.com) / m
        inertia = self.about(c) - other.about(c)
        inertia = 0.5 * (inertia + inertia.T)
        w, V = np.linalg.eigh(inertia)
        # Round-off can leave tiny negative eigenvalues; a real deficit is an error.
        if w[0] < -1e-9 * max(w[-1], 1e-12):
            raise InvalidSpecError(
                "mass", other.mass, "a share of the rod that leaves a realisable remainder"
            )
        inertia = (V * np.maximum(w, 0.0)) @ V.T
        return Body(m, c, inertia)

    def transformed(self, rotation, translation) -> Body:
        """The same body expressed in a parent frame (``x_parent = R x + p``)."""
        R = np.asarray(rotation, float)
        return Body(
            self.mass, R @ self.com + np.asarray(translation, float), R @ self.inertia @ R.T
        )


def point_mass(mass: float, position) -> Body:
    """A point mass [kg] at ``position`` [m]."""
    return Body(float(mass), np.asarray(position, float).copy(), np.zeros((3, 3)))


def uniform_rod(mass: float, start, direction, length: float, radius: float = 0.0) -> Body:
    """A uniform solid round rod from ``start`` along the unit ``direction``.

    .. math::

        I_c = m\\left(\\frac{l^2}{12} + \\frac{r^2}{4}\\right)(I - dd^T) + m\\frac{r^2}{2}\\,dd^T

    Args:
        mass: Rod mass [kg].
        start: Position of one end [m].
        direction: Unit vector along the rod.
        length: Rod length [m].
        radius: Section radius [m] (rotary and polar inertia of the section).
    """
    d = np.asarray(direction, float)
    dd = np.outer(d, d)
    transverse = mass * (length**2 / 12.0 + radius**2 / 4.0)
    inertia = transverse * (np.eye(3) - dd) + 0.5 * mass * radius**2 * dd
    return Body(float(mass), np.asarray(start, float) + 0.5 * length * d, inertia)
