"""The section-6 experiment with a compliant grasp: the box can slip.

The compliant grasp is chosen where the plant is chosen, not on the system:
``run_experiment(system, plant="compliant", contact=ContactParameters(...))``,
or ``run_experiment(system, plant=CompliantGrasp(...))`` for the held start's
options (:class:`CompliantGrasp`). The :class:`~flexarm.cooperative.CooperativeSystem`
is the same either way: it is the rigid plant and the kinematics the law sees.
The plant is :mod:`flexarm.contact` (the box a free body held by two friction
patches) in the scenario's one sample loop
(:class:`~flexarm.control.scenario.compliant_plant.CompliantPlant`): the same
set-up, rest start, desired task and law as on the rigid plant, ``controller=``
included. The law reads the arms' joint state (through a rigid
:class:`~flexarm.state.SystemState` of the same arms, whose hand-carried object
frames are what the law believes the object to be) and the wrist sensors, which
now read the patch wrenches.

**Held start.** Before ``t = 0`` the law squeezes the box for ``pre_roll``
seconds on the rigid plant, holding the initial pose (the hands closing on the
box before the experiment). At ``t = 0`` the plant switches to the compliant
grasp in the state the pre-roll reached, with the patch anchors solved so that
the patches carry exactly the wrenches the hands exerted
(:func:`~flexarm.contact.integrator.held_state`): arms, law and contacts start
in a held equilibrium. If the squeeze cannot hold the box (:math:`2\\mu F_n`
below its weight for ADAM) the bristles start at the Coulomb limit and the box
slides at once. The squeeze at ``t = 0`` is the law's steady state: the target
with ``law="integral"``, :math:`K_{hp}/(1+K_{hp})` of it with the paper's law.

**Columns** (besides :data:`~flexarm.control.scenario.run.CSV_COLUMNS`):
``slip_1, slip_2``: tangential displacement of the box relative to each hand
since ``t = 0`` [m]; ``F_n1, F_n2``: normal forces [N]; ``stick_1, stick_2``:
1 while the contact sticks; ``held``: 1 while both patches are on their hands'
faces, 0 at the last sample of a run whose object was lost. Once a hand has
slid off its face (the box's half-size from the contact point) the box is lost
and the run ends at that sample: the run is shorter than ``duration``, its
last row has ``held = 0``, Fig. 8's title says so and the summary
(:mod:`flexarm.control.outputs.summary`) says "object LOST".

The compliant grasp has no compiled kernel: it runs on the Python path, its
pre-roll too (``kernel=`` does not apply). It is no plant for the linear
model: its patches are unilateral and its friction sticks or slides.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexarm.contact import CompliantSystem, ContactParameters
from flexarm.control.scenario.result import CSV_COLUMNS, ExperimentResult, experiment_result
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive

__all__ = [
    "COMPLIANT_COLUMNS",
    "CompliantExperimentResult",
    "CompliantGrasp",
    "compliant_result",
    "write_compliant_csv",
]

#: Extra columns of a compliant run.
COMPLIANT_COLUMNS = ("slip_1", "slip_2", "F_n1", "F_n2", "stick_1", "stick_2", "held")


@dataclass(frozen=True, eq=False)
class CompliantGrasp:
    """The compliant grasp as the plant of a run (see the module docstring).

    Attributes:
        contact: The contact parameters (``None``: :class:`~flexarm.contact.ContactParameters()`,
            the paper's), or a :class:`~flexarm.contact.CompliantSystem` of the
            run's system, prebuilt (its parameters and patches; built once for
            many runs).
        pre_roll: Squeeze time before ``t = 0`` on the rigid plant [s], >= 0.
        welded: Run the same schedule (the pre-roll, then ``t = 0``) on the
            rigid weld instead: the reference of the rigid-limit check. Its
            ``closure`` is then the rigid plant's, its contact columns are
            placeholders (no slip, held).
    """

    contact: ContactParameters | CompliantSystem | None = None
    pre_roll: float = 1.0
    welded: bool = False

    def __post_init__(self):
        if self.contact is not None and not isinstance(
            self.contact, ContactParameters | CompliantSystem
        ):
            raise InvalidInputError(
                "contact", self.contact, "a ContactParameters or a CompliantSystem (or None)"
            )
        object.__setattr__(
            self, "pre_roll", check_positive("pre_roll", self.pre_roll, allow_zero=True)
        )
        if not isinstance(self.welded, bool):
            raise InvalidInputError("welded", self.welded, "True or False")

    def compliant_system(self, system: CooperativeSystem) -> CompliantSystem | None:
        """The :class:`~flexarm.contact.CompliantSystem` of ``system`` (``None`` when welded).

        Raises:
            InvalidInputError: a prebuilt one of another system (field ``contact``).
        """
        if self.welded:
            return None
        if isinstance(self.contact, CompliantSystem):
            if self.contact.system is not system:
                raise InvalidInputError(
                    "contact", self.contact, "a CompliantSystem of the run's system"
                )
            return self.contact
        return CompliantSystem(system, self.contact or ContactParameters())

    def pre_roll_periods(self, control_period: float) -> int:
        """Control periods of the pre-roll (``pre_roll`` rounded to whole periods)."""
        return round(self.pre_roll / control_period)


class CompliantExperimentResult(NamedTuple):
    """A run with the compliant grasp.

    Attributes:
        base: The usual :class:`~flexarm.control.scenario.run.ExperimentResult`
            (``closure``: distance between the two hand-carried object frames;
            ``f_r_solver``: the wrist sensors' internal wrench, object frame: the
            compliant grasp has no closed-chain solve).
        contact: The :data:`COMPLIANT_COLUMNS` per sample ``(N, 7)``.
        object_position: The box's true centre, world frame ``(N, 3)`` [m]
            (for the rigid plant, the object frame carried by hand 1).
        object_rotation: Its rotation vector, world frame ``(N, 3)`` [rad].
    """

    base: ExperimentResult
    contact: np.ndarray
    object_position: np.ndarray
    object_rotation: np.ndarray

    @property
    def law(self) -> str:
        return self.base.law

    @property
    def t(self) -> np.ndarray:
        return self.base.t

    @property
    def references(self) -> np.ndarray:
        return self.base.references

    @property
    def columns(self) -> tuple:
        """All column names: the usual ones, then :data:`COMPLIANT_COLUMNS`."""
        return CSV_COLUMNS + COMPLIANT_COLUMNS

    def column(self, name: str) -> np.ndarray:
        """One column by name (usual or compliant)."""
        if name in COMPLIANT_COLUMNS:
            return self.contact[:, COMPLIANT_COLUMNS.index(name)]
        return self.base.column(name)


def compliant_result(
    system: CooperativeSystem, name: str, desired, log, rotation_initial, law_log=None
) -> CompliantExperimentResult:
    """A compliant run's result from its record.

    Args:
        system: The cooperative system.
        name: The run's name.
        desired: The run's desired task (:class:`~flexarm.control.scenario.sample_loop.DesiredTask`).
        log: The :class:`~flexarm.control.scenario.compliant_plant.CompliantLog`.
        rotation_initial: :math:`R_a(0)` ``(3, 3)``.
        law_log: The law's ``log()`` (``None``: none).
    """
    samples = log.samples
    base = experiment_result(
        system, name, desired, samples, rotation_initial, law_log, samples.h[:, 6:12].copy()
    )
    return CompliantExperimentResult(base, log.contact, log.object_position, log.object_rotation)


def write_compliant_csv(result: CompliantExperimentResult, path: str | Path) -> None:
    """Write the usual columns and :data:`COMPLIANT_COLUMNS` (SI units) to ``path``."""
    if result.base.report.shape[1] != len(CSV_COLUMNS):
        raise InvalidInputError(
            "result", result.base.report.shape, f"{len(CSV_COLUMNS)} columns (an ADAM-like pair)"
        )
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS + COMPLIANT_COLUMNS)
        for row, extra in zip(result.base.report, result.contact, strict=True):
            w.writerow([repr(float(x)) for x in (*row, *extra)])
