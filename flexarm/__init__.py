"""flexarm: rigid-flexible multibody robots on Pinocchio."""

# First: pick ProxSuite's bit-reproducible build before anything imports it.
from . import _proxsuite  # noqa: F401, I001

from .exceptions import (
    ConvergenceError,
    FlexarmError,
    GraspError,
    InvalidInputError,
    InvalidSpecError,
    SingularityError,
    SolverError,
    URDFError,
)
from .model import FlexibleModel, Spring
from .spec import FlexibleLinkSpec, load_specs, specs_from_dicts
from .urdf_swap import make_flexible

__all__ = [
    "ConvergenceError",
    "FlexarmError",
    "FlexibleLinkSpec",
    "FlexibleModel",
    "GraspError",
    "InvalidInputError",
    "InvalidSpecError",
    "SingularityError",
    "SolverError",
    "Spring",
    "URDFError",
    "load_specs",
    "make_flexible",
    "specs_from_dicts",
]

__version__ = "0.1.0"
