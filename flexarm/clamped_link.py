"""A single flexible link clamped at the root of its elastic part.

:func:`clamped_link_model` builds the rod of a :class:`~flexarm.spec.FlexibleLinkSpec`
alone (horizontal, along world x, clamped at its root, tip mass included) in any
link model; :func:`clamped_link_response` measures on it what
:mod:`flexarm.links.beam_theory` gives in closed form: the first bending
frequency, the tip deflection under a tip force, the tip twist under a tip
torque, the sag under gravity and the first torsion frequency (optionally with a
disk of rotary inertia ``tip_inertia`` at the tip). ``flexarm validate``
(:mod:`flexarm.control.link_accuracy.report`) and the tests compare the two. It builds
models, so it sits above :mod:`flexarm.links` (which only describes the chains).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from flexarm.exceptions import InvalidSpecError
from flexarm.input_checks import check_positive
from flexarm.links.beam_theory import (
    cantilever_first_frequency,
    gravity_sag,
    shaft_torsion_frequency,
    tip_deflection,
    tip_twist,
)
from flexarm.mechanics import locked_joint_modes, static_equilibrium
from flexarm.model import FlexibleModel
from flexarm.modes import mode_character
from flexarm.spec import FlexibleLinkSpec
from flexarm.urdf_swap import make_flexible

__all__ = [
    "ClampedLinkResponse",
    "clamped_link_model",
    "clamped_link_reference",
    "clamped_link_response",
]


class ClampedLinkResponse(NamedTuple):
    """What one clamped link does.

    Attributes:
        frequency: First bending frequency [Hz].
        tip_deflection: Tip deflection along the first bending axis under ``force`` [m].
        tip_twist: Tip twist under ``torque`` [rad] (0 for models without torsion).
        sag: Tip sag under gravity [m].
        force: The tip force [N].
        torque: The tip torque [N m].
        torsion_frequency: First torsion frequency [Hz]: the lowest mode with
            most of its strain energy in twist (NaN for models without torsion).
    """

    frequency: float
    tip_deflection: float
    tip_twist: float
    sag: float
    force: float
    torque: float
    torsion_frequency: float = float("nan")


def _urdf(spec: FlexibleLinkSpec, mass: float, tip_inertia: float = 0.0) -> str:
    l = spec.length
    disk = (
        ""
        if tip_inertia == 0.0
        else f"""
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>
      <inertia ixx="{tip_inertia!r}" ixy="0" ixz="0" iyy="{0.5 * tip_inertia!r}" iyz="0"
        izz="{0.5 * tip_inertia!r}"/></inertial>
  """
    )
    return f"""<?xml version="1.0"?>
<robot name="clamped_{spec.link}">
  <link name="clamp"/>
  <joint name="clamp_joint" type="fixed">
    <parent link="clamp"/><child link="{spec.link}"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="{spec.link}">
    <inertial><origin xyz="{l!r} 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="end_joint" type="fixed">
    <parent link="{spec.link}"/><child link="end"/>
    <origin xyz="{l!r} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="end">{disk}</link>
</robot>
"""


def clamped_link_model(
    spec: FlexibleLinkSpec,
    model: str | None = None,
    segments: int | None = None,
    torsion: bool | None = None,
    tip_inertia: float = 0.0,
) -> FlexibleModel:
    """The elastic part of ``spec`` alone, along x, clamped at its root.

    The whole of ``spec.mass`` is the elastic part's (rod plus tip point mass);
    the bending axes are y and z, gravity is :math:`-9.81\\,e_z` [m/s^2].

    Args:
        spec: The link (its ``tip`` is ignored: the elastic part is the link).
        model: Link model (default: the spec's).
        segments: Segments of the ``precise`` model (default: the spec's).
        torsion: Twist coordinate of ``beam`` / ``beam2`` (default: the spec's).
        tip_inertia: Rotary inertia about the link axis (x) of a thin massless
            disk at the tip [kg m^2] (>= 0; half of it about y and z, as a
            disk's: it adds rotary inertia to the bending modes, which the
            bending closed form leaves out).
    """
    tip_inertia = check_positive("tip_inertia", tip_inertia, allow_zero=True)
    if spec.mass is None:
        raise InvalidSpecError(
            "mass", None, "the elastic part's mass [kg] (a clamped link has no URDF mass)"
        )
    over = {"tip": None, "axes": ("y", "z")}
    if model is not None:
        over["model"] = model
    if segments is not None:
        over["segments"] = segments
    if torsion is not None:
        over["torsion"] = torsion
    spec = dataclasses.replace(spec, **over)
    return FlexibleModel.from_urdf(make_flexible(_urdf(spec, spec.mass, tip_inertia), [spec]))


def clamped_link_response(
    fm: FlexibleModel, force: float = 10.0, torque: float = 1.0
) -> ClampedLinkResponse:
    """Measure a :func:`clamped_link_model`: frequency, tip deflection, twist and sag.

    Args:
        fm: A clamped link model.
        force: Tip force along the first bending axis (y) [N].
        torque: Tip torque about the link axis (x) [N m].
    """
    (spec,) = fm.links
    tip = fm.frame_id(f"{spec.link}_tip")
    q0 = fm.neutral()
    data = fm.model.createData()
    pin.framesForwardKinematics(fm.model, data, q0)
    p0 = data.oMf[tip].translation.copy()

    def tip_pose(q):
        pin.framesForwardKinematics(fm.model, data, q)
        return data.oMf[tip]

    w = np.array([0.0, force, 0.0, 0.0, 0.0, 0.0])
    q = static_equilibrium(fm, q0, f"{spec.link}_tip", w, gravity=False).q
    deflection = float(tip_pose(q).translation[1] - p0[1])
    w = np.array([0.0, 0.0, 0.0, torque, 0.0, 0.0])
    q = static_equilibrium(fm, q0, f"{spec.link}_tip", w, gravity=False).q
    twist = float(pin.log3(tip_pose(q).rotation)[0])
    q = static_equilibrium(fm, q0).q
    sag = float(p0[2] - tip_pose(q).translation[2])
    modes = locked_joint_modes(fm, q0)
    twist_share = mode_character(fm, modes.shapes, q0).shares[:, 0, 2]
    torsional = np.flatnonzero(twist_share > 0.5)
    f_t = float(modes.frequencies[torsional[0]]) if torsional.size else float("nan")
    freq = float(modes.frequencies[0])
    return ClampedLinkResponse(freq, deflection, twist, sag, float(force), float(torque), f_t)


def clamped_link_reference(
    spec: FlexibleLinkSpec,
    force: float = 10.0,
    torque: float = 1.0,
    g: float = 9.81,
    tip_inertia: float = 0.0,
) -> ClampedLinkResponse:
    """The closed forms of :mod:`flexarm.links.beam_theory` for the same link.

    The rod carries :math:`\\rho A` per length; the rest of ``spec.mass`` is
    the tip point mass. Deflection and frequency use ``EI_y``; the torsion
    frequency is :func:`~flexarm.links.beam_theory.shaft_torsion_frequency` with
    the rod's :math:`\\rho I_p = \\rho A (d^2 + d_i^2)/8` and the disk ``tip_inertia``
    [kg m^2] (NaN without a diameter).
    """
    rip = spec.rod_mass_per_length * (2.0 * spec.inertia_radius) ** 2 / 8.0
    f_t = (
        shaft_torsion_frequency(spec.torsional_stiffness, rip, spec.length, tip_inertia)
        if rip > 0.0 or tip_inertia > 0.0
        else float("nan")
    )
    rho_a = spec.rod_mass_per_length
    m_tip = spec.mass - spec.rod_mass
    return ClampedLinkResponse(
        cantilever_first_frequency(spec.EI_y, rho_a, spec.length, m_tip),
        tip_deflection(force, spec.EI_y, spec.length),
        tip_twist(torque, spec.torsional_stiffness, spec.length),
        gravity_sag(spec.EI_z, rho_a, spec.length, m_tip, g),
        float(force),
        float(torque),
        f_t,
    )
