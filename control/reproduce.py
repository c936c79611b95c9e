"""``flexarm reproduce``: the paper's section-6 experiment, both force laws, written to files.

:func:`reproduce` runs :func:`~flexarm.control.scenario.run_experiment` with the
``paper`` and ``integral`` laws on the ADAM pair and writes ``paper.csv``,
``integral.csv`` and ``fig8.png`` (and ``joints.png`` with ``joints=True``).
Two runs write byte-identical files.
"""

from __future__ import annotations

from pathlib import Path

from .result import write_csv
from .scenario import Experiment, run_experiment

__all__ = ["reproduce"]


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
    torsion: bool = False,
) -> dict:
    """``flexarm reproduce``: both laws on ADAM, two CSV files and Fig. 8.

    Args:
        out_dir: Output folder.
        progress: Progress bars and a summary.
        experiment: Scenario parameters (default :class:`Experiment`).
        model: Link model of ADAM's links 3 and 5 (:mod:`flexarm.links`).
        segments: Segments per link of the ``precise`` model.
        plant: ``"nonlinear"`` or ``"linear"`` (both laws on the ZOH plant, same files).
        joints: Add the joint trajectory columns to the CSV files
            (:func:`joint_columns`) and write ``joints.png``.
        grasp: ``"rigid"`` (the KKT weld) or ``"compliant"`` (the box held by
            friction, :mod:`flexarm.control.compliant`; the CSVs get the slip,
            normal-force and stick columns, Fig. 8 a slip row).
        contact: :class:`flexarm.contact.ContactParameters` of a compliant grasp.
        internal_force: Desired :math:`{}^aF_{rx}` [N] (default: the experiment's).
        internal_moment: Desired :math:`{}^aN_{rz}` [N m] (default: the experiment's).
        torsion: Twist coordinates for ``beam`` / ``beam2`` links (``--torsion``).

    Returns:
        The two :class:`ExperimentResult` (or ``CompliantExperimentResult``) by law name.
    """
    import dataclasses

    from flexarm.adam.system import adam_system

    from .plotting import plot_fig8

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if internal_force is not None or internal_moment is not None:
        experiment = experiment or Experiment()
        experiment = dataclasses.replace(
            experiment,
            internal_force=experiment.internal_force if internal_force is None else internal_force,
            internal_moment=(
                experiment.internal_moment if internal_moment is None else internal_moment
            ),
        )
    system = adam_system(
        model=model, segments=segments, grasp=grasp, contact=contact, torsion=torsion
    )
    results = {}
    for law in ("paper", "integral"):
        results[law] = run_experiment(system, law, experiment, progress=progress, plant=plant)
        if grasp == "compliant":
            from .compliant import write_compliant_csv

            write_compliant_csv(results[law], out / f"{law}.csv")
            continue
        write_csv(results[law], out / f"{law}.csv", joints=joints)
    plot_fig8(results, out / "fig8.png")
    if joints:
        from .joint_plot import plot_joints

        plot_joints(results, out / "joints.png")
    if progress:
        for law, r in results.items():
            last = r.t >= r.t[-1] - 1.0
            print(
                f"{law:9s} last second: F_rx = {r.column('F_rx')[last].mean():7.3f} N, "
                f"N_rz = {r.column('N_rz')[last].mean():6.4f} N m, "
                f"y_a = {r.column('y_a')[-1]:.4f} m"
                + (
                    f", slip = {max(r.column('slip_1')[-1], r.column('slip_2')[-1]):.2e} m"
                    f" at t = {r.t[-1]:.3f} s"
                    if grasp == "compliant"
                    else ""
                )
            )
        print(f"wrote {out / 'paper.csv'}, {out / 'integral.csv'}, {out / 'fig8.png'}")
    return results
