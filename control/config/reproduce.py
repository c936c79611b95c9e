"""``flexarm reproduce``: the paper's section-6 experiment, both force laws, written to files.

:func:`reproduce` runs :func:`~flexarm.control.scenario.run.run_experiment` with the
``paper`` and ``integral`` laws on the ADAM pair and writes ``paper.csv``,
``integral.csv`` and ``fig8.png`` (and ``joints.png`` with ``joints=True``).
Two runs write byte-identical files.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from flexarm.contact.patch import ContactParameters
from flexarm.control.outputs.summary import RunSummary, summarize
from flexarm.control.scenario.result import write_csv
from flexarm.control.scenario.run import Experiment, plant_choice, run_experiment
from flexarm.exceptions import InvalidInputError

__all__ = ["GRASPS", "ReproduceOutput", "grasp_plant", "reproduce"]

#: The grasp models of ``flexarm reproduce --grasp``: the hands welded to the box
#: (the plant ``plant``) or the box held by friction (the compliant plant).
GRASPS = ("rigid", "compliant")


class ReproduceOutput(NamedTuple):
    """What :func:`reproduce` ran and wrote.

    Attributes:
        results: The two runs by law name (``ExperimentResult`` or ``CompliantExperimentResult``).
        summaries: Their :class:`~flexarm.control.outputs.summary.RunSummary` by law name.
        files: The written files by name.
    """

    results: dict
    summaries: dict[str, RunSummary]
    files: dict[str, Path]


def grasp_plant(grasp: str, plant: str, contact=None) -> tuple[str, object]:
    """``(plant, contact)`` of :func:`~flexarm.control.scenario.run.run_experiment` for a grasp.

    The rigid grasp runs on ``plant``; the compliant grasp is a plant of its own
    (``"compliant"`` with ``contact``), and it refuses the linear plant with the
    physical reason (:func:`~flexarm.control.scenario.run.plant_choice`).

    Raises:
        InvalidInputError: an unknown ``grasp``; ``contact`` with the rigid grasp;
            ``plant="linear"`` with the compliant grasp (field ``plant``).
    """
    if grasp not in GRASPS:
        raise InvalidInputError("grasp", grasp, f"one of {GRASPS}")
    if grasp == "rigid":
        if contact is not None:
            raise InvalidInputError("contact", contact, "None with grasp='rigid'")
        return plant, None
    if plant != "nonlinear":  # linear, or unknown: named with its reason
        plant_choice(plant, contact or ContactParameters())
    return "compliant", contact


def reproduce(
    out_dir: str | Path = "results",
    progress: bool = True,
    experiment=None,
    model: str = "paper",
    segments: int = 10,
    plant: str = "nonlinear",
    joints: bool = False,
    grasp: str = "rigid",
    contact=None,
    internal_force: float | None = None,
    internal_moment: float | None = None,
    object_mass: float | None = None,
    torsion: bool = False,
) -> ReproduceOutput:
    """``flexarm reproduce``: both laws on ADAM, two CSV files and Fig. 8.

    Args:
        out_dir: Output folder.
        progress: Progress bars (the command prints the summaries).
        experiment: Scenario parameters (default :class:`Experiment`).
        model: Link model of ADAM's links 3 and 5 (:mod:`flexarm.links`).
        segments: Segments per link of the ``precise`` model.
        plant: ``"nonlinear"`` or ``"linear"`` (both laws on the ZOH plant, same files)
            of the rigid grasp; the compliant grasp has a plant of its own (and
            refuses ``"linear"``, with the physical reason).
        joints: Add the joint trajectory columns to the CSV files
            (:func:`joint_columns`) and write ``joints.png``.
        grasp: ``"rigid"`` (the KKT weld) or ``"compliant"`` (the box held by
            friction: the plant ``"compliant"`` of
            :func:`~flexarm.control.scenario.run.run_experiment`,
            :mod:`flexarm.control.scenario.compliant`; the CSVs get the slip,
            normal-force, stick and held columns, Fig. 8 a slip row).
        contact: :class:`flexarm.contact.ContactParameters` of a compliant grasp
            (``None``: the paper's).
        internal_force: Desired :math:`{}^aF_{rx}` [N] (default: the experiment's).
        internal_moment: Desired :math:`{}^aN_{rz}` [N m] (default: the experiment's).
        object_mass: Mass of the box [kg] (default: ``object_mass`` of
            :mod:`flexarm.adam.params`, 0.5 kg).
        torsion: Twist coordinates for ``beam`` / ``beam2`` links (``--torsion``).
    """
    from flexarm.adam.system import adam_system

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    experiment = _squeeze(experiment or Experiment(), internal_force, internal_moment)
    params = _params(object_mass)
    system = adam_system(params, model=model, segments=segments, torsion=torsion)
    run_plant, run_contact = grasp_plant(grasp, plant, contact)
    results, files = {}, {}
    for law in ("paper", "integral"):
        results[law] = run_experiment(
            system, law, experiment, progress=progress, plant=run_plant, contact=run_contact
        )
        files[f"{law}.csv"] = _write_csv(results[law], out / f"{law}.csv", joints)
    title = _title(plant, grasp, model, params, object_mass is not None)
    files.update(_figures(results, out, title, joints))
    summaries = {law: summarize(system, r, experiment) for law, r in results.items()}
    return ReproduceOutput(results, summaries, files)


def _write_csv(result, path: Path, joints: bool) -> Path:
    """One run's CSV: the paper's columns, the compliant grasp's or the joints' added."""
    if hasattr(result, "contact"):
        from flexarm.control.scenario.compliant import write_compliant_csv

        write_compliant_csv(result, path)
    else:
        write_csv(result, path, joints=joints)
    return path


def _squeeze(experiment: Experiment, internal_force, internal_moment) -> Experiment:
    """``experiment`` with ``--internal-force`` [N] and ``--internal-moment`` [N m] where given."""
    import dataclasses

    if internal_force is None and internal_moment is None:
        return experiment
    return dataclasses.replace(
        experiment,
        internal_force=experiment.internal_force if internal_force is None else internal_force,
        internal_moment=experiment.internal_moment if internal_moment is None else internal_moment,
    )


def _params(object_mass):
    """ADAM's parameters, with ``--object-mass`` [kg] where given."""
    import dataclasses

    from flexarm.adam.params import PARAMS
    from flexarm.input_checks import check_positive

    if object_mass is None:
        return PARAMS
    p = PARAMS.object_mass
    value = check_positive("object_mass", object_mass)
    return dataclasses.replace(
        PARAMS, object_mass=dataclasses.replace(p, value=value, source="--object-mass")
    )


def _title(plant: str, grasp: str, model: str, params, heavier: bool) -> str:
    """Fig. 8's title: the paper's, or what differs from its run."""
    from flexarm.control.outputs.fig8 import FIG8_TITLE

    if plant == "linear":
        return "ADAM pair, section-6 experiment (linear ZOH plant, eq. 34)"
    if grasp == "compliant" or model != "paper" or heavier:
        return (
            f"ADAM pair, section-6 experiment ({model} link model, {grasp} grasp"
            f", {params.value('object_mass'):g} kg box)"
        )
    return FIG8_TITLE


def _figures(results: dict, out: Path, title: str, joints: bool) -> dict[str, Path]:
    """``fig8.png`` (and ``joints.png``) of both runs."""
    from flexarm.control.outputs.fig8 import plot_fig8

    files = {"fig8.png": out / "fig8.png"}
    plot_fig8(results, files["fig8.png"], title=title)
    if joints:
        from flexarm.control.outputs.joint_plot import plot_joints

        files["joints.png"] = out / "joints.png"
        plot_joints(results, files["joints.png"])
    return files
