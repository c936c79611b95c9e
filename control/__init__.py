"""Controllers for cooperative flexible arms, installed as ``flexarm.control``.

This folder is ``control/`` in the repository but is installed only as the
subpackage ``flexarm.control`` (never as a top-level ``control``, the name of
python-control).
"""

from .base import Controller
from .hybrid import ControlOutput, SymmetricHybridController, TaskMeasurement
from .scenario import (
    CSV_COLUMNS,
    Experiment,
    ExperimentResult,
    reproduce,
    run_experiment,
    write_csv,
)
from .servo import VelocityServo
from .trajectory import QuinticTrajectory

__all__ = [
    "CSV_COLUMNS",
    "ControlOutput",
    "Controller",
    "Experiment",
    "ExperimentResult",
    "QuinticTrajectory",
    "SymmetricHybridController",
    "TaskMeasurement",
    "VelocityServo",
    "reproduce",
    "run_experiment",
    "write_csv",
]
