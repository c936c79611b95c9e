"""The ADAM dual-arm robot of the reference paper (section 5)."""

from .arm import (
    REPO_URDF_DIR,
    adam_arm_armature,
    adam_arm_model,
    adam_arm_specs,
    adam_flexible_urdf,
    adam_rigid_urdf,
    write_adam_urdfs,
)
from .params import PARAMS, AdamParams, Param

__all__ = [
    "PARAMS",
    "REPO_URDF_DIR",
    "AdamParams",
    "Param",
    "adam_arm_armature",
    "adam_arm_model",
    "adam_arm_specs",
    "adam_flexible_urdf",
    "adam_rigid_urdf",
    "write_adam_urdfs",
]
