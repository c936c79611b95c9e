"""The contact law of one patch: unilateral normal spring-damper, Coulomb friction.

With the patch displacement :math:`d` and its rate :math:`\\dot d` (six
components ``n, t1, t2, phi_n, phi_t1, phi_t2``, see
:mod:`flexarm.contact.patch`) and the anchor :math:`a` (the unloaded pose),
the wrench the hand exerts on the object, in patch axes, is

.. math::

    \\delta = d_n - a_n, \\qquad
    F_n = \\begin{cases} \\max(0,\\; k_n\\delta + c_n\\dot\\delta) & \\delta > 0 \\\\
    0 & \\delta \\le 0 \\;(\\text{open})\\end{cases}

(it pushes, never pulls), tilting moments :math:`k_n r^2/4\\,(\\phi_t - a_\\phi)
+ c_n r^2/4\\,\\dot\\phi_t` while closed, and friction:

* ``"elasto-plastic"`` (default): a bristle spring
  :math:`F_t^{trial} = k_t u + c_t\\dot u`, :math:`u = d_t - a_t`, projected
  onto the Coulomb disc :math:`|F_t| \\le \\mu F_n`. After each step the
  anchor slides (return mapping) so that :math:`k_t|u| \\le \\mu F_n`: while
  the load is inside the cone the anchor does not move, so the contact sticks
  with no creep; at the limit it slides with :math:`|F_t| = \\mu F_n`.
  Torsion about the normal is the same law with :math:`k_t r^2/2`,
  :math:`c_t r^2/2` and the limit :math:`\\mu F_n\\,2r/3`. Tangential and
  torsional limits are applied separately (a decision: the coupled
  limit surface of a disc is not modelled).
* ``"regularized"`` (the paper's ADAMS law, for comparison):
  :math:`F_t = \\mu F_n\\,\\dot u/\\max(|\\dot u|, v_\\epsilon)`, linear inside
  the band :math:`\\pm v_\\epsilon`; it creeps under any steady tangential load.

When the contact opens, the tangential and torsional anchors follow the hand
(the bristle relaxes); the normal and tilt anchors are the object's geometry
and never move.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .patch import ContactParameters

__all__ = ["PatchWrench", "patch_energy", "patch_wrench", "slide_anchor"]


class PatchWrench(NamedTuple):
    """The wrench of one patch.

    Attributes:
        wrench: Wrench the hand exerts on the object, patch axes, at the patch
            origin ``(6,)`` [N, N m].
        normal_force: :math:`F_n` [N] (>= 0).
        closed: Whether the hand touches the face (:math:`\\delta > 0`).
        stick: Closed, and neither the tangential nor the torsional friction at
            its limit.
    """

    wrench: np.ndarray
    normal_force: float
    closed: bool
    stick: bool


def _cap(force: np.ndarray, limit: float) -> tuple[np.ndarray, bool]:
    """Project ``force`` onto the disc of radius ``limit``; second value: inside."""
    norm = float(np.sqrt(force @ force))
    if norm <= limit:
        return force, True
    return force * (limit / norm), False


def patch_wrench(
    params: ContactParameters, d: np.ndarray, d_dot: np.ndarray, anchor: np.ndarray
) -> PatchWrench:
    """The contact law (module docstring) at one instant.

    Args:
        params: Contact parameters.
        d: Patch displacement ``(6,)`` [m, rad].
        d_dot: Its rate ``(6,)`` [m/s, rad/s].
        anchor: The patch anchor ``(6,)`` [m, rad].
    """
    w = np.zeros(6)
    delta = d[0] - anchor[0]
    if delta <= 0.0:
        return PatchWrench(w, 0.0, False, False)
    k, c = params.stiffness_vector, params.damping_vector
    f_n = max(0.0, k[0] * delta + c[0] * d_dot[0])
    w[0] = f_n
    w[4:6] = k[4:6] * (d[4:6] - anchor[4:6]) + c[4:6] * d_dot[4:6]
    mu = params.friction_coefficient
    r_eff = params.torsional_radius
    if params.friction_model == "elasto-plastic":
        f_t = k[1:3] * (d[1:3] - anchor[1:3]) + c[1:3] * d_dot[1:3]
        w[1:3], stick_t = _cap(f_t, mu * f_n)
        m_n = np.array([k[3] * (d[3] - anchor[3]) + c[3] * d_dot[3]])
        m_n, stick_n = _cap(m_n, mu * f_n * r_eff)
        w[3] = m_n[0]
    else:
        band = params.velocity_band
        u_dot = d_dot[1:3]
        speed = float(np.sqrt(u_dot @ u_dot))
        w[1:3] = (mu * f_n / max(speed, band)) * u_dot
        w[3] = mu * f_n * r_eff * d_dot[3] / max(abs(d_dot[3]), band / r_eff)
        stick_t = speed < band
        stick_n = abs(d_dot[3]) * r_eff < band
    return PatchWrench(w, f_n, True, bool(stick_t and stick_n))


def slide_anchor(
    params: ContactParameters, d: np.ndarray, anchor: np.ndarray, normal_force: float
) -> tuple[np.ndarray, bool]:
    """The return mapping of the elasto-plastic law, after a step.

    Args:
        params: Contact parameters.
        d: Patch displacement at the end of the step ``(6,)``.
        anchor: The anchor before the update ``(6,)``.
        normal_force: :math:`F_n` at the end of the step [N].

    Returns:
        The new anchor and whether it slid. An open contact (``normal_force``
        0 and :math:`\\delta \\le 0`) resets the tangential and torsional anchors
        to ``d``; the regularised law never moves them.
    """
    a = anchor.copy()
    if params.friction_model != "elasto-plastic":
        return a, False
    if d[0] - anchor[0] <= 0.0:
        a[1:4] = d[1:4]
        return a, False
    k = params.stiffness_vector
    mu = params.friction_coefficient
    slid = False
    u = d[1:3] - a[1:3]
    limit = mu * normal_force / k[1]
    norm = float(np.sqrt(u @ u))
    if norm > limit:
        a[1:3] = d[1:3] - u * (limit / norm)
        slid = True
    phi = d[3] - a[3]
    limit_n = mu * normal_force * params.torsional_radius / k[3]
    if abs(phi) > limit_n:
        a[3] = d[3] - np.sign(phi) * limit_n
        slid = True
    return a, slid


def patch_energy(params: ContactParameters, d: np.ndarray, anchor: np.ndarray) -> float:
    """Elastic energy stored in a closed patch, 0 if open [J].

    .. math::

        V = \\tfrac12 k_n\\delta^2 + \\tfrac12 k_t|u|^2 + \\tfrac12 k_\\phi\\phi_n^2
        + \\tfrac12 k_{tilt}|\\phi_t|^2

    (the bristle terms only for the elasto-plastic law).
    """
    s = d - anchor
    if s[0] <= 0.0:
        return 0.0
    k = np.array(params.stiffness_vector)
    if params.friction_model != "elasto-plastic":
        k[1:4] = 0.0
    return 0.5 * float(k @ (s * s))
