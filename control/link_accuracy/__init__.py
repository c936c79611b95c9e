"""The link models against beam theory and ``precise``, and a verdict (``flexarm validate``).

May import :mod:`~flexarm.control.scenario` and below; the clamped-link
station it compares is :mod:`flexarm.clamped_link`, the arm any
:class:`~flexarm.one_arm.OneArm` (:mod:`~flexarm.control.link_accuracy.subject`).
Modules: the variants (:mod:`.variants`), the arm under validation
(:mod:`.subject`), the rows of each section (:mod:`.rows`, :mod:`.experiment`),
the verdict (:mod:`.verdict`), the printed tables (:mod:`.table`), the figure
(:mod:`.plot`) and :func:`validate` (:mod:`.report`).
"""

from __future__ import annotations

from flexarm.control.link_accuracy.experiment import experiment_rows
from flexarm.control.link_accuracy.plot import plot_validation
from flexarm.control.link_accuracy.report import DEFAULT_SECTIONS, validate, write_validation
from flexarm.control.link_accuracy.rows import (
    ValidationRow,
    arm_modes,
    arm_rows,
    cost_rows,
    single_link_rows,
)
from flexarm.control.link_accuracy.subject import (
    ValidatedArm,
    adam_validated_arm,
    validated_arms,
)
from flexarm.control.link_accuracy.variants import MODELS, REFERENCE, LinkVariant
from flexarm.control.link_accuracy.verdict import ModelVerdict, format_verdicts, verdicts

__all__ = [
    "DEFAULT_SECTIONS",
    "MODELS",
    "REFERENCE",
    "LinkVariant",
    "ModelVerdict",
    "ValidatedArm",
    "ValidationRow",
    "adam_validated_arm",
    "arm_modes",
    "arm_rows",
    "cost_rows",
    "experiment_rows",
    "format_verdicts",
    "plot_validation",
    "single_link_rows",
    "validate",
    "validated_arms",
    "verdicts",
    "write_validation",
]
