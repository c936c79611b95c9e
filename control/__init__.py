"""Controllers for cooperative flexible arms, installed as ``flexarm.control``.

This folder is ``control/`` in the repository but is installed only as the
subpackage ``flexarm.control`` (never as a top-level ``control``, the name of
python-control).

Parameter sweeps live in the subpackage :mod:`flexarm.control.sweep`, imported
on demand (it loads Dask).
"""

from .base import Controller
from .hybrid import ControlOutput, SymmetricHybridController, TaskMeasurement
from .linear_loop import (
    ModalAnalysis,
    SampledLoop,
    k_hp_stability_limit,
    modal_analysis,
    sampled_loop,
)
from .linear_plant import LinearPlant
from .mode_plot import plot_mode_shapes
from .posture import PostureTask, posture_task
from .reproduce import reproduce
from .scenario import (
    CSV_COLUMNS,
    Experiment,
    ExperimentResult,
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
    "LinearPlant",
    "ModalAnalysis",
    "PostureTask",
    "QuinticTrajectory",
    "SampledLoop",
    "SymmetricHybridController",
    "TaskMeasurement",
    "VelocityServo",
    "k_hp_stability_limit",
    "modal_analysis",
    "plot_mode_shapes",
    "posture_task",
    "reproduce",
    "run_experiment",
    "sampled_loop",
    "write_csv",
]
