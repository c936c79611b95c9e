"""The paper's section-6 experiment: :func:`run_experiment` dispatches to its plants.

The object moves forward along the object frame's y axis (world ``+x`` for the
ADAM pair) by a quintic of ``motion_distance`` over ``motion_duration``,
starting at ``t = 0``, then holds until ``duration``. From ``t = 0`` the arms
squeeze it with the desired internal force :math:`{}^aF_{rx}` and moment
:math:`{}^aN_{rz}` (a step); the other internal components are 0.
Position-controlled directions: the object's absolute pose (:math:`S = I_6`
on :math:`z_a`); force-controlled: the internal force/moment.

Reported coordinates (CSV, figure) are in the object's initial frame
:math:`\\Sigma_{a}(0)` placed at the world origin: ``x_a`` along the squeeze line
(from hand 1 to hand 2), ``y_a`` forward, ``gamma_a`` the yaw about z;
``F_rx, F_ry, N_rz`` are the internal force/moment in the object frame, read
from the simulated wrist sensors at the control samples.

One loop for every plant: the set-up (:mod:`flexarm.control.scenario.run_setup`:
the law, the start, the plan, the desired task), the rest start
(:mod:`flexarm.control.scenario.rest`) and the sample loop
(:mod:`flexarm.control.scenario.sample_loop`) are the same whatever ``plant`` is;
the plants (:mod:`flexarm.control.scenario.plants`: the closed chain on the
compiled or the Python path; :mod:`flexarm.control.scenario.linear_plant`;
:mod:`flexarm.control.scenario.compliant_plant`) differ only in what one sample
does, so ``controller=`` runs on each. The parameters live in
:mod:`flexarm.control.scenario.experiment`, the result columns in
:mod:`flexarm.control.scenario.result`. This module sits above all of them.
"""

from __future__ import annotations

import warnings

from flexarm.control.laws.hybrid import LAWS
from flexarm.control.scenario.compliant import (
    CompliantExperimentResult,
    CompliantGrasp,
    compliant_result,
)
from flexarm.control.scenario.compliant_plant import compliant_plant
from flexarm.control.scenario.experiment import PLANTS, Experiment, check_workspace
from flexarm.control.scenario.linear_plant import check_linear_plant, linear_plant
from flexarm.control.scenario.result import (
    CSV_COLUMNS,
    ExperimentResult,
    experiment_result,
    joint_columns,
    reference_columns,
    report_columns,
    write_csv,
)
from flexarm.control.scenario.run_cost import DEFAULT_MAX_STEPS, check_run_cost
from flexarm.control.scenario.run_diagnosis import explain_failure
from flexarm.control.scenario.run_setup import RunSetup, prepare_run
from flexarm.control.scenario.sample_loop import run_samples
from flexarm.control.scenario.servo import VelocityServo
from flexarm.cooperative import CooperativeSystem
from flexarm.deflection_range import deflection_warning
from flexarm.exceptions import ConvergenceError, FlexarmWarning, InvalidInputError, SolverError
from flexarm.kernel import use_kernel

__all__ = [
    "CSV_COLUMNS",
    "PLANTS",
    "Experiment",
    "ExperimentResult",
    "check_workspace",
    "joint_columns",
    "plant_choice",
    "reference_columns",
    "report_columns",
    "run_experiment",
    "write_csv",
]


def run_experiment(
    system: CooperativeSystem | None = None,
    law: str = "paper",
    experiment: Experiment | None = None,
    servo: VelocityServo | None = None,
    progress: bool = False,
    plant: str | CompliantGrasp = "nonlinear",
    kernel: bool | str | None = None,
    controller=None,
    contact=None,
    max_steps: float = DEFAULT_MAX_STEPS,
) -> ExperimentResult | CompliantExperimentResult:
    """Run the section-6 experiment on a plant.

    Args:
        system: The cooperative system (default: the ADAM pair).
        law: ``"paper"`` or ``"integral"`` (see :mod:`flexarm.control.laws.hybrid`).
        experiment: Scenario parameters.
        servo: Velocity servos (default: ADAM's), of the system's armature.
        progress: Show a tqdm progress bar.
        plant: ``"nonlinear"`` (the closed chain, the rigid grasp's KKT weld;
            semi-implicit Euler), ``"linear"`` (eq. 34's ZOH model at the run's rest,
            :mod:`~flexarm.control.scenario.linear_plant`), ``"compliant"`` (the box held
            by friction, :mod:`~flexarm.control.scenario.compliant`, with ``contact``),
            or a :class:`~flexarm.control.scenario.compliant.CompliantGrasp`.
        kernel: ``"python"``, ``"compiled"`` or ``"auto"`` (default: ``FLEXARM_KERNEL``,
            else ``"auto"``): the rigid plant (the linear plant's rest start) on
            :class:`flexarm.kernel.StepKernel` (same results to rounding) or in Python.
            The compliant grasp runs on the Python path.
        controller: The control law, replacing the hybrid law ``law`` names:
            a law object (:mod:`flexarm.control.laws.interface`), a factory
            ``f(system, servo_gain, experiment, law)`` returning one, or the name
            of a built-in (:data:`flexarm.control.laws.registry.CONTROLLERS`);
            ``None``: the hybrid law ``law`` (eqs. 27-29). Every plant.
        contact: The compliant grasp's :class:`~flexarm.contact.ContactParameters`
            (default: the paper's) or a prebuilt :class:`~flexarm.contact.CompliantSystem`
            of ``system``; with ``plant="compliant"`` only.
        max_steps: Most physics steps, rest and pre-roll included (``--max-steps``).

    Returns:
        An :class:`ExperimentResult`; on the compliant grasp a
        :class:`~flexarm.control.scenario.compliant.CompliantExperimentResult`.

    Raises:
        InvalidInputError: an unknown plant; ``contact`` without the compliant
            plant; a pair the linear plant cannot model (field ``plant``, with the
            physical reason); a servo whose size or armature differs from the system's;
            a run above ``max_steps`` (``duration``); on failure, a gain outside the
            loop's stable range or a target (:mod:`~flexarm.control.scenario.run_diagnosis`).
    """
    given = (plant, contact, system, law, experiment, servo, controller, max_steps)
    choice, system, exp = _checked_inputs(*given)
    return _set_up_and_run(choice, system, exp, (law, servo, controller), kernel, progress)


def _set_up_and_run(choice, system, exp, law_inputs: tuple, kernel, progress):
    """The set-up and the run on ``choice``; a failure named by its cause if it can be."""
    law, servo, controller = law_inputs
    setup = prepare_run(system, law, exp, servo, controller)
    try:
        return _run_on(choice, system, setup, exp, kernel, progress)
    except (SolverError, ConvergenceError) as exc:
        named = explain_failure(system, setup.servo_gain, exp, law, controller, exc)
        if named is None:
            raise
        raise named from exc


def _checked_inputs(plant, contact, system, law, experiment, servo, controller, max_steps):
    """The plant choice, the system and the experiment of a run, its inputs and cost checked."""
    choice = plant_choice(plant, contact)
    system = _adam() if system is None else system
    exp = Experiment() if experiment is None else experiment
    check_run_inputs(system, law, exp, servo, controller)
    # the cost before the memory: the estimate names the run's length whatever memory is free
    check_run_cost(exp, max_steps, choice.pre_roll if isinstance(choice, CompliantGrasp) else 0)
    check_run_memory(system, exp)
    if choice == "linear":
        check_linear_plant(system)
    return choice, system, exp


def _run_on(choice, system, setup: RunSetup, exp, kernel, progress):
    """The run of ``setup`` on the plant ``choice`` (:func:`plant_choice`)."""
    if isinstance(choice, CompliantGrasp):
        return _run_compliant(system, setup, choice, exp, progress)
    return _run_closed_chain(system, setup, choice == "linear", exp, kernel, progress)


def _adam() -> CooperativeSystem:
    from flexarm.adam.system import adam_system

    return adam_system()


def plant_choice(plant, contact=None) -> str | CompliantGrasp:
    """``"nonlinear"``, ``"linear"`` or the :class:`CompliantGrasp` that ``plant`` and ``contact`` name.

    Raises:
        InvalidInputError: an unknown ``plant``; ``contact`` with a plant other
            than ``"compliant"`` (field ``plant`` on the linear one: the
            compliant grasp cannot be linearised).
    """
    if isinstance(plant, CompliantGrasp):
        if contact is not None:
            raise InvalidInputError("contact", contact, "None with a CompliantGrasp (its contact)")
        return plant
    if not isinstance(plant, str) or plant not in PLANTS:
        raise InvalidInputError("plant", plant, f"one of {PLANTS} or a CompliantGrasp")
    if plant == "compliant":
        return CompliantGrasp(contact)
    if contact is not None and plant == "linear":
        raise InvalidInputError(
            "plant",
            plant,
            "'compliant' or 'nonlinear' with a compliant grasp (contact=...)",
            "the compliant grasp has no linearisation: its patches push but never pull and its "
            "friction sticks or slides",
        )
    if contact is not None:
        raise InvalidInputError("contact", contact, "None unless plant='compliant'")
    return plant


def _run(system, setup: RunSetup, compiled: bool, label, plant=None):
    """The sample loop of ``setup`` on ``plant`` (``None``: the rigid plant on ``compiled``'s path)."""
    return run_samples(
        system,
        setup.law,
        setup.desired,
        setup.q0,
        setup.servo_gain,
        setup.integrator,
        setup.n_sub,
        compiled,
        progress_label=label,
        rest_periods=setup.rest_periods,
        rest_tolerance=setup.rest_tolerance,
        plant=plant,
    )


def _run_closed_chain(system, setup: RunSetup, linear: bool, exp, kernel, progress):
    """The run on the rigid grasp: the closed chain on ``kernel``'s path, or its linear model."""
    compiled = use_kernel(kernel, system)
    make = linear_plant(compiled, exp.control_period) if linear else None
    label = f"{setup.name} law" if progress else None
    log = _run(system, setup, compiled, label, make)
    result = experiment_result(
        system, setup.name, setup.desired, log, setup.rotation_initial, _law_log(setup.law)
    )
    return _checked(system, result)


def _run_compliant(system, setup: RunSetup, grasp: CompliantGrasp, exp, progress):
    """The run on the compliant grasp (always the Python path: no compiled contact model)."""
    make = compliant_plant(
        grasp.compliant_system(system), grasp.pre_roll_periods(exp.control_period)
    )
    kind = "rigid" if grasp.welded else "compliant"
    label = f"{setup.name} law, {kind} grasp" if progress else None
    log = _run(system, setup, False, label, make)
    result = compliant_result(
        system, setup.name, setup.desired, log, setup.rotation_initial, _law_log(setup.law)
    )
    return result._replace(base=_checked(system, result.base))


def _law_log(law) -> dict | None:
    """The law's per-sample record (its ``log()``), or ``None`` without one."""
    return law.log() if callable(getattr(law, "log", None)) else None


def _checked(system: CooperativeSystem, result: ExperimentResult) -> ExperimentResult:
    """``result`` with a warning if its deflections leave the small-deflection range."""
    if result.configurations is None:
        return result
    message = deflection_warning(system.fmodel, result.configurations)
    if not message:
        return result
    warnings.warn(message, FlexarmWarning, stacklevel=3)
    return result._replace(warnings=(*result.warnings, message))


def check_run_inputs(system, law, experiment, servo, controller=None) -> None:
    """Types of :func:`~flexarm.control.run_experiment`'s arguments.

    With a ``controller``, ``law`` is only the run's name.

    Raises:
        InvalidInputError: a ``system`` that is no
            :class:`~flexarm.cooperative.CooperativeSystem`, an ``experiment``
            that is no ``Experiment``, an unknown ``law``, or a ``servo`` that is no
            :class:`~flexarm.control.scenario.servo.VelocityServo`.
    """
    from flexarm.cooperative import CooperativeSystem

    if not isinstance(system, CooperativeSystem):
        raise InvalidInputError("system", system, "a CooperativeSystem (or None: ADAM)")
    if not isinstance(experiment, Experiment):
        raise InvalidInputError("experiment", experiment, "an Experiment (or None: the paper's)")
    if not isinstance(law, str) or (controller is None and law not in LAWS):
        raise InvalidInputError("law", law, f"one of {LAWS}" if controller is None else "a name")
    if servo is not None and not isinstance(servo, VelocityServo):
        raise InvalidInputError("servo", servo, "a VelocityServo (or None: ADAM's)")


def check_run_memory(system, experiment) -> None:
    """Raise :class:`InvalidInputError` (field ``duration``) if the run's record would not fit in memory.

    The record holds ``duration / control_period`` samples of the system's state.
    """
    from flexarm.sizes import check_fits, run_bytes

    n_samples = round(experiment.duration / experiment.control_period) + 1
    check_fits(
        "duration",
        experiment.duration,
        run_bytes(n_samples, system.nq, system.fmodel.n_theta),
        f"the record of {n_samples} control samples",
    )
