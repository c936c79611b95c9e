"""``python -m flexarm.adam``: regenerate the shipped ADAM URDFs in ``urdf/``."""

from .arm import REPO_URDF_DIR, write_adam_urdfs

write_adam_urdfs()
print(f"wrote {REPO_URDF_DIR / 'adam_arm.urdf'} and {REPO_URDF_DIR / 'adam_arm_flex.urdf'}")
