"""One arm named by its rigid URDF and its flexible links, at a posture.

What ``flexarm info``, ``flexarm modes`` and ``flexarm validate`` take for one arm
(``URDF --spec SPEC [--posture joint=value,...]``, or one arm of a pair
configuration, :mod:`flexarm.control.config.arms`): the rigid URDF, the
:class:`~flexarm.spec.FlexibleLinkSpec` of each flexible link, the joint values
of its posture and the joints it keeps locked. :meth:`OneArm.model` builds it in
any link model (:func:`~flexarm.urdf_swap.make_flexible`, then
:meth:`~flexarm.model.FlexibleModel.from_urdf`), :meth:`OneArm.configuration`
puts a model of it at its posture, and :meth:`OneArm.station_specs` gives each
link with the mass of its elastic part (the URDF link's whole mass when the spec
leaves ``mass`` out, which is what :func:`~flexarm.urdf_swap.make_flexible` moves to the
tip) for the clamped-link station of :mod:`flexarm.clamped_link`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import InvalidSpecError, URDFError
from .joint_spec import FlexibleJointSpec
from .joints import set_joint_values
from .model import FlexibleModel
from .spec import FlexibleLinkSpec
from .urdf_read import read_urdf_text, urdf_label
from .urdf_swap import make_flexible

__all__ = ["OneArm", "urdf_link_masses"]


def urdf_link_masses(urdf: str | Path) -> dict[str, float]:
    """Each link's ``<inertial><mass value>`` of a URDF [kg] (0 for a link without one).

    Raises:
        URDFError: the URDF cannot be read or is not well-formed XML.
    """
    from lxml import etree

    text = read_urdf_text(urdf)
    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"{urdf_label(urdf)} is not well-formed XML: {exc}") from exc
    out = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        out[link.get("name")] = 0.0 if mass is None else float(mass.get("value", "0"))
    return out


@dataclass(frozen=True)
class OneArm:
    """One flexible arm: a rigid URDF, its flexible links, a posture and locked joints.

    Attributes:
        urdf: The rigid arm's URDF file.
        links: Its flexible links.
        posture: Joint values of the posture, ``((joint, value), ...)`` [rad or m];
            the joints not named stay at the URDF's neutral configuration.
        locked: Joints kept rigid, ``((joint, value), ...)`` [rad or m].
        label: How the commands name the arm (``"ur5_robot.urdf"``, ``"arm 1 of ur5_pair.toml"``).
        posture_name: How the commands name the posture (``"posture"``, ``"grasp"``).
        gravity: World gravity [m/s^2].
        joints: Its flexible joints (:mod:`flexarm.joint_spec`); with ``links``, at
            least one flexible link or joint.
    """

    urdf: Path
    links: tuple[FlexibleLinkSpec, ...]
    posture: tuple[tuple[str, float], ...] = ()
    locked: tuple[tuple[str, float], ...] = ()
    label: str = ""
    posture_name: str = "posture"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    joints: tuple[FlexibleJointSpec, ...] = ()

    def __post_init__(self):
        links, joints = tuple(self.links), tuple(self.joints)
        if not all(isinstance(s, FlexibleLinkSpec) for s in links) or not all(
            isinstance(j, FlexibleJointSpec) for j in joints
        ):
            raise InvalidSpecError("link", self.links, "flexible links ([[link]] tables)")
        if not links and not joints:
            raise InvalidSpecError(
                "link", self.links, "one or more flexible links or joints ([[link]], [[joint]])"
            )
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "urdf", Path(self.urdf))
        for name in ("posture", "locked"):
            pairs = tuple((str(k), float(v)) for k, v in dict(getattr(self, name)).items())
            object.__setattr__(self, name, pairs)
        if not self.label:
            object.__setattr__(self, "label", self.urdf.name)

    def specs(
        self, model: str | None = None, segments: int | None = None, torsion: bool | None = None
    ) -> list[FlexibleLinkSpec]:
        """The links, with ``model``, ``segments`` and ``torsion`` replaced where given.

        Raises:
            InvalidSpecError: a link cannot take that model (rod data missing, ...).
        """
        over = {
            k: v
            for k, v in (("model", model), ("segments", segments), ("torsion", torsion))
            if v is not None
        }
        return [dataclasses.replace(s, **over) if over else s for s in self.links]

    def model(
        self, model: str | None = None, segments: int | None = None, torsion: bool | None = None
    ) -> FlexibleModel:
        """The flexible arm in link model ``model`` (default: each link's own), locked joints removed."""
        urdf = make_flexible(self.urdf, self.specs(model, segments, torsion), joints=self.joints)
        return FlexibleModel.from_urdf(urdf, gravity=self.gravity, locked=dict(self.locked) or None)

    def configuration(self, fm: FlexibleModel, posture=None) -> np.ndarray:
        """``fm``'s neutral configuration with the posture's joint values (deflections 0).

        Args:
            fm: A model of this arm (:meth:`model`).
            posture: Joint values ``{joint: value}`` [rad or m] (default: the arm's).
        """
        values = dict(self.posture if posture is None else posture)
        return set_joint_values(fm.model, fm.neutral(), values, "posture")

    def station_specs(self) -> list[FlexibleLinkSpec]:
        """Each link with the mass of its elastic part: the spec's, else the URDF link's [kg]."""
        masses = None
        out = []
        for spec in self.links:
            if spec.mass is None:
                masses = urdf_link_masses(self.urdf) if masses is None else masses
                spec = dataclasses.replace(spec, mass=masses.get(spec.link) or None)
            out.append(spec)
        return out

    def locked_modes(self, fm: FlexibleModel, posture=None):
        """The arm's modes with its joints locked, at the static equilibrium of its posture.

        The undamped modes of :func:`~flexarm.mechanics.locked_joint_modes`, each with
        its modal damping ratio :math:`\\zeta = \\phi^T C_{ee} \\phi / 2\\omega`
        (mass-normalised :math:`\\phi`), as a :class:`~flexarm.modes.ModalTable` of
        case ``"locked"`` over all of ``v``.

        Args:
            fm: A model of this arm (:meth:`model`).
            posture: Joint values ``{joint: value}`` [rad or m] (default: the arm's).

        Returns:
            ``(table, q)``: the table and the equilibrium configuration [rad, m].
        """
        from .mechanics import locked_joint_modes, static_equilibrium

        q = static_equilibrium(fm, self.configuration(fm, posture)).q
        modes = locked_joint_modes(fm, q)
        shapes = np.zeros((fm.nv, modes.frequencies.size))
        shapes[fm.e_idx_v] = modes.shapes
        return _table("locked", fm, modes.frequencies, shapes), q

    def free_modes(self, fm: FlexibleModel, posture=None):
        """The arm's modes with its motors free (no servo), at the same equilibrium.

        :func:`~flexarm.mechanics.motor_free_modes` (the springs' stiffness on all of
        ``v``; the joint directions are rigid modes), each with its modal damping
        ratio, as a :class:`~flexarm.modes.ModalTable` of case ``"free"``.

        Returns:
            ``(table, q)``: the table and the configuration [rad, m].
        """
        from .mechanics import motor_free_modes, static_equilibrium

        q = static_equilibrium(fm, self.configuration(fm, posture)).q
        modes = motor_free_modes(fm, q)
        return _table("free", fm, modes.frequencies, modes.shapes), q


def _table(case: str, fm: FlexibleModel, frequencies, shapes):
    """A modal table of undamped modes ``shapes`` (mass-normalised, over ``v``) with modal damping.

    :math:`\\zeta = \\phi^T C \\phi / 2\\omega`; a mode below
    :data:`~flexarm.modes.RIGID_TOL` [rad/s], or below 1e-6 of the highest (the
    eigensolver's rounding of a zero), is rigid.
    """
    from .modes import RIGID_TOL, continuous_modes

    w = 2 * np.pi * np.asarray(frequencies, float)
    rigid = w < max(RIGID_TOL, 1e-6 * float(np.max(w, initial=0.0)))
    zeta = np.array(
        [0.0 if r else shapes[:, i] @ fm.C @ shapes[:, i] / (2 * w[i]) for i, r in enumerate(rigid)]
    )
    s = -zeta * w + 1j * w * np.sqrt(np.maximum(1 - zeta**2, 0.0))
    s[rigid] = 0.0
    return continuous_modes(case, s, shapes)
