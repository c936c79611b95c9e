"""A compliant grasp with Coulomb friction: the object is a free body and can slip.

* :mod:`flexarm.contact.patch`: :class:`ContactParameters` (stiffness,
  damping, μ, patch radius, friction model) and :class:`ContactPatch`
  (contact point, normal) -- frozen dataclasses.
* :mod:`flexarm.contact.friction`: the patch law (unilateral normal,
  elasto-plastic or regularised friction, torsion, tilt).
* :mod:`flexarm.contact.system`: :class:`CompliantSystem` (arms + free-flyer
  object) and :class:`CompliantState`.
* :mod:`flexarm.contact.integrator`: build-then-solve time steps and the held
  initial state.
"""

from .friction import PatchWrench, patch_energy, patch_wrench, slide_anchor
from .integrator import CompliantEuler, CompliantRK4, CompliantStep, held_state
from .patch import FRICTION_MODELS, ContactParameters, ContactPatch, default_patches
from .system import CompliantState, CompliantSystem, ContactForces

__all__ = [
    "FRICTION_MODELS",
    "CompliantEuler",
    "CompliantRK4",
    "CompliantState",
    "CompliantStep",
    "CompliantSystem",
    "ContactForces",
    "ContactParameters",
    "ContactPatch",
    "PatchWrench",
    "default_patches",
    "held_state",
    "patch_energy",
    "patch_wrench",
    "slide_anchor",
]
