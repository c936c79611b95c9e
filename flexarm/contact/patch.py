"""Contact patch geometry and contact parameters of a compliant grasp.

Each hand touches the object through a flat circular **patch**. Its frame is
fixed to the object: origin at the contact point ``point_in_object`` on the
object's face, first axis the face's **inward normal** ``normal_in_object``
(the direction in which the hand pushes the object), then two tangent axes.
A copy of the same frame rides on the hand (it coincides with the object's
copy in the configuration the grasp was defined in). The relative pose of the
hand's copy in the object's copy,

.. math::

    d = [d_n,\\; d_{t1},\\; d_{t2},\\; \\phi_n,\\; \\phi_{t1},\\; \\phi_{t2}]
    \\quad [m, rad],

minus the patch's **anchor** (its unloaded relative pose) is what the patch
springs see (:mod:`flexarm.contact.friction`).

**Defaults and decisions (the paper's ADAMS model gives only k and μ).**

* Normal stiffness ``1e4`` N/m and μ = 0.2: section 5.5 of the paper.
* Normal damping ``20`` N s/m: assumed; a damping ratio of 0.2 for the
  0.25 kg half of the ADAM box on one contact, :math:`c/(2\\sqrt{k m})`.
* Tangential stiffness and damping (the elasto-plastic bristle): equal to the
  normal ones unless given (an isotropic pad).
* Patch radius ``0.05`` m: assumed, half of the ADAM hand length (0.1 m, the
  hand's pad spans it). A uniform disc of normal springs :math:`k_n` gives the
  tilting stiffness :math:`k_n r^2/4` about each tangent axis; a disc of
  tangential springs gives the torsional stiffness :math:`k_t r^2/2`; uniform
  pressure gives the torsional friction limit :math:`\\mu F_n \\cdot 2r/3`.
* The tilting moment is not limited to :math:`F_n r` (the pad is assumed to
  stay flat on the face, as a rigid pad pressed on a rigid face would while
  the centre of pressure stays inside it); for ADAM's 0.5 N m internal moment
  at 10 N the centre of pressure sits exactly at the rim of a 0.05 m pad.
* The paper's regularised law (``friction_model="regularized"``) is kept for
  comparison, with the band ``velocity_band`` = 0.001 m/s (section 5.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError
from ..input_checks import as_finite_vector, check_positive

__all__ = [
    "FRICTION_MODELS",
    "MAX_FRICTION_COEFFICIENT",
    "ContactParameters",
    "ContactPatch",
    "default_patches",
]

#: ``"elasto-plastic"``: bristle spring anchored while sticking, sliding at the
#: Coulomb limit (sticks without creep). ``"regularized"``: the paper's ADAMS
#: law, friction :math:`\\mu F_n` saturated outside ``±velocity_band`` (creeps).
FRICTION_MODELS = ("elasto-plastic", "regularized")


#: Largest Coulomb friction coefficient of a patch [-] (real materials: below about 2).
MAX_FRICTION_COEFFICIENT = 10.0


@dataclass(frozen=True)
class ContactParameters:
    """Stiffness, damping and friction of the hand-object contacts.

    Attributes:
        normal_stiffness: :math:`k_n` [N/m], > 0.
        normal_damping: :math:`c_n` [N s/m], >= 0. The normal force
            :math:`\\max(0, k_n\\delta + c_n\\dot\\delta)` never pulls.
        friction_coefficient: Coulomb :math:`\\mu` [-], in [0, :data:`MAX_FRICTION_COEFFICIENT`].
        patch_radius: :math:`r` [m] of the circular patch, > 0 (tilting and
            torsional stiffness, torsional friction).
        friction_model: One of :data:`FRICTION_MODELS`.
        tangential_stiffness: Bristle stiffness :math:`k_t` [N/m] (default
            :math:`k_n`), > 0.
        tangential_damping: Bristle damping :math:`c_t` [N s/m] (default
            :math:`c_n`), >= 0.
        velocity_band: Half-width of the regularised law's band [m/s], > 0.
    """

    normal_stiffness: float = 1.0e4
    normal_damping: float = 20.0
    friction_coefficient: float = 0.2
    patch_radius: float = 0.05
    friction_model: str = "elasto-plastic"
    tangential_stiffness: float | None = None
    tangential_damping: float | None = None
    velocity_band: float = 1.0e-3

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("normal_stiffness", check_positive("normal_stiffness", self.normal_stiffness))
        set_(
            "normal_damping",
            check_positive("normal_damping", self.normal_damping, allow_zero=True),
        )
        mu = check_positive("friction_coefficient", self.friction_coefficient, allow_zero=True)
        if mu > MAX_FRICTION_COEFFICIENT:
            raise InvalidInputError(
                "friction_coefficient",
                self.friction_coefficient,
                f"a Coulomb coefficient at most {MAX_FRICTION_COEFFICIENT:g} [-]",
                "dry friction of real materials is below about 2 (rubber on rubber ~1-2); a "
                "grip that never slips is the rigid grasp",
            )
        set_("friction_coefficient", mu)
        set_("patch_radius", check_positive("patch_radius", self.patch_radius))
        set_("velocity_band", check_positive("velocity_band", self.velocity_band))
        if self.friction_model not in FRICTION_MODELS:
            raise InvalidInputError(
                "friction_model", self.friction_model, f"one of {FRICTION_MODELS}"
            )
        kt = (
            self.normal_stiffness
            if self.tangential_stiffness is None
            else self.tangential_stiffness
        )
        ct = self.normal_damping if self.tangential_damping is None else self.tangential_damping
        set_("tangential_stiffness", check_positive("tangential_stiffness", kt))
        set_("tangential_damping", check_positive("tangential_damping", ct, allow_zero=True))
        r2 = self.patch_radius**2
        kn, cn = self.normal_stiffness, self.normal_damping
        kt, ct = self.tangential_stiffness, self.tangential_damping
        k = np.array([kn, kt, kt, 0.5 * kt * r2, 0.25 * kn * r2, 0.25 * kn * r2])
        c = np.array([cn, ct, ct, 0.5 * ct * r2, 0.25 * cn * r2, 0.25 * cn * r2])
        k.setflags(write=False)
        c.setflags(write=False)
        set_("_k", k)
        set_("_c", c)

    # Derived patch properties (uniform disc, see the module docstring).
    @property
    def tilt_stiffness(self) -> float:
        """:math:`k_n r^2 / 4` [N m/rad] about each tangent axis."""
        return 0.25 * self.normal_stiffness * self.patch_radius**2

    @property
    def tilt_damping(self) -> float:
        """:math:`c_n r^2 / 4` [N m s/rad]."""
        return 0.25 * self.normal_damping * self.patch_radius**2

    @property
    def torsional_stiffness(self) -> float:
        """:math:`k_t r^2 / 2` [N m/rad] about the normal."""
        return 0.5 * self.tangential_stiffness * self.patch_radius**2

    @property
    def torsional_damping(self) -> float:
        """:math:`c_t r^2 / 2` [N m s/rad]."""
        return 0.5 * self.tangential_damping * self.patch_radius**2

    @property
    def torsional_radius(self) -> float:
        """Effective friction radius :math:`2r/3` of a uniformly pressed disc [m]."""
        return 2.0 * self.patch_radius / 3.0

    @property
    def stiffness_vector(self) -> np.ndarray:
        """Stiffness of the components ``(n, t1, t2, phi_n, phi_t1, phi_t2)`` (read-only)."""
        return self._k

    @property
    def damping_vector(self) -> np.ndarray:
        """Damping of the six patch components, same order (read-only)."""
        return self._c


@dataclass(frozen=True, eq=False)
class ContactPatch:
    """Where one hand touches the object.

    Attributes:
        point_in_object: Contact point on the object's face, object frame [m].
        normal_in_object: Inward unit normal of the face (the direction the
            hand pushes the object), object frame.
        transform_patch_to_hand: Pose of the hand's copy of the patch frame in
            the hand's grasp frame (identity when the patch origin is the grasp
            point and the frames were aligned at the grasp configuration).
        face_half_extents: How far the hand may slide from the contact point
            along the two tangent axes before it leaves the face [m] (``None``:
            an unbounded face). Off the face the contact is open.
    """

    point_in_object: np.ndarray
    normal_in_object: np.ndarray
    transform_patch_to_hand: pin.SE3
    face_half_extents: tuple[float, float] | None = None

    def __post_init__(self):
        p = as_finite_vector("point_in_object", self.point_in_object, 3)
        n = as_finite_vector("normal_in_object", self.normal_in_object, 3)
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidInputError("normal_in_object", n, "a non-zero direction")
        object.__setattr__(self, "point_in_object", p)
        object.__setattr__(self, "normal_in_object", n / norm)
        if not isinstance(self.transform_patch_to_hand, pin.SE3):
            raise InvalidInputError(
                "transform_patch_to_hand", self.transform_patch_to_hand, "a pinocchio.SE3"
            )
        if self.face_half_extents is not None:
            ext = tuple(
                check_positive("face_half_extents", e) for e in np.ravel(self.face_half_extents)
            )
            if len(ext) != 2:
                raise InvalidInputError("face_half_extents", ext, "two half-extents [m]")
            object.__setattr__(self, "face_half_extents", ext)

    def on_face(self, d) -> bool:
        """Whether a patch displacement ``d`` keeps the hand on the face."""
        if self.face_half_extents is None:
            return True
        return abs(d[1]) <= self.face_half_extents[0] and abs(d[2]) <= self.face_half_extents[1]

    @property
    def rotation_patch_to_object(self) -> np.ndarray:
        """Columns: normal, then two tangents (right-handed)."""
        n = self.normal_in_object
        helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        t2 = helper - (helper @ n) * n
        t2 /= np.linalg.norm(t2)
        t1 = np.cross(t2, n)
        return np.column_stack([n, t1, t2])

    @property
    def transform_patch_to_object(self) -> pin.SE3:
        """Pose of the patch frame in the object frame."""
        return pin.SE3(self.rotation_patch_to_object, self.point_in_object.copy())


def default_patches(obj) -> tuple[ContactPatch, ContactPatch]:
    """Patches at the object's grasp points, normals along the line between them.

    Hand 1 pushes along the direction from grasp point 1 to grasp point 2, hand 2
    the opposite way; the hands' patch frames coincide with the object's at the
    grasp placements of ``obj`` (a :class:`~flexarm.cooperative.RigidObject`).
    If the object has a box ``size``, each face extends half the box's size
    along each tangent axis from the contact point (the hand holds the face at
    its centre); otherwise the faces are unbounded.
    """
    p1, p2 = (g.translation for g in obj.grasp_placements)
    line = p2 - p1
    if np.linalg.norm(line) < 1e-9:
        raise InvalidInputError("object.grasp_placements", line, "two distinct grasp points")
    patches = []
    for i, (p, n) in enumerate(((p1, line), (p2, -line))):
        probe = ContactPatch(p, n, pin.SE3.Identity())
        # transform_patch_to_hand = transform_object_to_grasp * transform_patch_to_object
        to_hand = obj.grasp_placements[i].inverse() * probe.transform_patch_to_object
        ext = None
        if obj.size is not None:
            R = probe.rotation_patch_to_object
            size = np.asarray(obj.size, dtype=float)
            ext = tuple(0.5 * float(np.abs(R[:, j]) @ size) for j in (1, 2))
        patches.append(ContactPatch(p, n, to_hand, ext))
    return tuple(patches)
