"""The section-6 scenario and its plants (may import :mod:`flexarm.control.laws`).

:func:`run_experiment` (:mod:`~flexarm.control.scenario.run`) runs an
:class:`Experiment` on a plant: the closed-chain dynamics on the compiled or the
Python path (:mod:`~flexarm.control.scenario.plants`), the compliant grasp
(:mod:`~flexarm.control.scenario.compliant`, :mod:`~flexarm.control.scenario.compliant_plant`)
or the ZOH linear model (:mod:`~flexarm.control.scenario.linear_plant`), all
after one set-up (:mod:`~flexarm.control.scenario.run_setup`) through one sample loop
(:mod:`~flexarm.control.scenario.sample_loop`) with the rest start
(:mod:`~flexarm.control.scenario.rest`); the record becomes an
:class:`ExperimentResult` (:mod:`~flexarm.control.scenario.result`).
"""

from __future__ import annotations

from flexarm.control.scenario.compliant import (
    COMPLIANT_COLUMNS,
    CompliantExperimentResult,
    CompliantGrasp,
    compliant_result,
    write_compliant_csv,
)
from flexarm.control.scenario.compliant_plant import (
    CompliantLog,
    CompliantPlant,
    compliant_plant,
)
from flexarm.control.scenario.experiment import (
    PLANTS,
    Experiment,
    check_workspace,
    theta_names,
)
from flexarm.control.scenario.experiment_checks import (
    MIN_STEP,
    check_experiment,
    guard_keywords,
    prefixed,
)
from flexarm.control.scenario.linear_loop import (
    ModalAnalysis,
    SampledLoop,
    experiment_controller,
    k_hp_stability_limit,
    modal_analysis,
    sampled_loop,
)
from flexarm.control.scenario.linear_plant import (
    LinearPlant,
    LinearSamplePlant,
    check_linear_plant,
    linear_plant,
)
from flexarm.control.scenario.plants import (
    KernelPlant,
    PlantSample,
    PythonPlant,
    add_torques,
)
from flexarm.control.scenario.rest import (
    REST_ACCELERATION,
    settle,
    start_acceleration,
)
from flexarm.control.scenario.result import (
    CSV_COLUMNS,
    ExperimentResult,
    experiment_result,
    joint_columns,
    reference_columns,
    report_columns,
    write_csv,
)
from flexarm.control.scenario.run import (
    plant_choice,
    run_experiment,
)
from flexarm.control.scenario.run_setup import (
    RunSetup,
    prepare_run,
)
from flexarm.control.scenario.sample_log import (
    RestStart,
    SampleLog,
)
from flexarm.control.scenario.sample_loop import (
    DesiredTask,
    desired_task,
    run_samples,
)
from flexarm.control.scenario.servo import (
    VelocityServo,
)
from flexarm.control.scenario.trajectory import (
    QuinticTrajectory,
)

__all__ = [
    "COMPLIANT_COLUMNS",
    "CSV_COLUMNS",
    "MIN_STEP",
    "PLANTS",
    "REST_ACCELERATION",
    "CompliantExperimentResult",
    "CompliantGrasp",
    "CompliantLog",
    "CompliantPlant",
    "DesiredTask",
    "Experiment",
    "ExperimentResult",
    "KernelPlant",
    "LinearPlant",
    "LinearSamplePlant",
    "ModalAnalysis",
    "PlantSample",
    "PythonPlant",
    "QuinticTrajectory",
    "RestStart",
    "RunSetup",
    "SampleLog",
    "SampledLoop",
    "VelocityServo",
    "add_torques",
    "check_experiment",
    "check_linear_plant",
    "check_workspace",
    "compliant_plant",
    "compliant_result",
    "desired_task",
    "experiment_controller",
    "experiment_result",
    "guard_keywords",
    "joint_columns",
    "k_hp_stability_limit",
    "linear_plant",
    "modal_analysis",
    "plant_choice",
    "prefixed",
    "prepare_run",
    "reference_columns",
    "report_columns",
    "run_experiment",
    "run_samples",
    "sampled_loop",
    "settle",
    "start_acceleration",
    "theta_names",
    "write_compliant_csv",
    "write_csv",
]
