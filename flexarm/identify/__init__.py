"""Calibrate an arm's model to the arm itself: its flexible links fitted to measured modes.

``flexarm identify`` and :func:`identify`: measured locked-joint modes
(:mod:`~flexarm.identify.measured`), the free parameters
(:mod:`~flexarm.identify.parameters`), the arm evaluated at their values
(:mod:`~flexarm.identify.arm_model`), measured modes paired with the model's
(:mod:`~flexarm.identify.pairing`) and weighted by what the link model can
represent (:mod:`~flexarm.identify.accuracy`), the problem built
(:mod:`~flexarm.identify.problem`) and solved (:mod:`~flexarm.identify.fit`),
the result (:mod:`~flexarm.identify.calibrate`), its report
(:mod:`~flexarm.identify.report`) and the calibrated spec file
(:mod:`~flexarm.identify.spec_file`). See docs/identify.md.
"""

from .accuracy import MODEL_ACCURACY, mode_accuracy
from .arm_model import ArmModel, PostureModes
from .calibrate import Identification, ModeRow, ParameterRow, identify
from .fit import Identifiability, Solution, identifiability, solve
from .measured import (
    MeasuredMode,
    MeasuredModes,
    MeasuredPosture,
    load_measured,
    parse_measured,
)
from .pairing import Pairing, pair_modes
from .parameters import FreeParameter, apply_parameters, parse_free
from .problem import Problem, build_problem
from .report import format_report, report_dict, write_report
from .spec_file import spec_text, write_spec

__all__ = [
    "MODEL_ACCURACY",
    "ArmModel",
    "FreeParameter",
    "Identifiability",
    "Identification",
    "MeasuredMode",
    "MeasuredModes",
    "MeasuredPosture",
    "ModeRow",
    "Pairing",
    "ParameterRow",
    "PostureModes",
    "Problem",
    "Solution",
    "apply_parameters",
    "build_problem",
    "format_report",
    "identifiability",
    "identify",
    "load_measured",
    "mode_accuracy",
    "pair_modes",
    "parse_free",
    "parse_measured",
    "report_dict",
    "solve",
    "spec_text",
    "write_report",
    "write_spec",
]
