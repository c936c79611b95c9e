"""Outputs that fit any pair: the generic CSV and figure of a run.

The CSV (:func:`run_columns`, :func:`write_run_csv`) has

* ``t`` [s];
* the object's pose in its initial frame :math:`\\Sigma_a(0)` (origin at the
  initial centre): ``x, y, z`` [m] = :math:`R_a(0)^T(p_a - p_a(0))` and ``roll,
  pitch, yaw`` [rad], the roll-pitch-yaw angles of :math:`R_a(0)^T R_a`;
* the internal force and moment in the object frame, all six components
  ``F_rx, F_ry, F_rz, N_rx, N_ry, N_rz`` [N, N m] (wrist sensors, eq. 5);
* one ``delta_<spring joint>`` column per spring [m], in ``e`` order;
* ``limit_violations``: the number of actuated joints outside their limits;
* on the compliant grasp (a ``CompliantExperimentResult``), then the columns of
  :data:`~flexarm.control.scenario.compliant.COMPLIANT_COLUMNS` (slip [m], normal
  forces [N], stick, and ``held``: 0 on the last row of a run whose object was
  lost).

The figure (:func:`plot_run`) has four task panels (position, orientation,
internal force, internal moment) and one deflection panel per flexible link,
laid out in two columns; its title is the configuration's name. The ADAM pair's
paper layout (``CSV_COLUMNS``, Fig. 8) lives in :mod:`flexarm.control.scenario.run`
and :mod:`flexarm.control.outputs.fig8`.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.control.scenario.compliant import COMPLIANT_COLUMNS
from flexarm.control.scenario.run import ExperimentResult
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError

__all__ = [
    "POSE_COLUMNS",
    "WRENCH_COLUMNS",
    "plot_run",
    "run_columns",
    "run_table",
    "write_run_csv",
]

POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")
WRENCH_COLUMNS = ("F_rx", "F_ry", "F_rz", "N_rx", "N_ry", "N_rz")


def run_columns(system: CooperativeSystem, result=None) -> tuple[str, ...]:
    """Column names of the generic CSV of a run of ``system``.

    Args:
        system: The pair.
        result: The run; one on the compliant grasp (a result with ``contact``)
            adds :data:`~flexarm.control.scenario.compliant.COMPLIANT_COLUMNS`.
    """
    springs = tuple(f"delta_{s.joint}" for s in system.fmodel.springs)
    extra = COMPLIANT_COLUMNS if hasattr(result, "contact") else ()
    return ("t", *POSE_COLUMNS, *WRENCH_COLUMNS, *springs, "limit_violations", *extra)


def run_table(system: CooperativeSystem, result: ExperimentResult) -> np.ndarray:
    """The generic CSV's values, ``(N, len(run_columns(system)))``, SI units."""
    extra = [result.contact] if hasattr(result, "contact") else []
    result = getattr(result, "base", result)
    if result.limit_violations is None:
        raise InvalidInputError("result", result.law, "a result of run_experiment")
    if result.deflections.shape[1] != system.fmodel.n_e:
        raise InvalidInputError(
            "result.deflections", result.deflections.shape, f"{system.fmodel.n_e} springs"
        )
    n = result.t.size
    R0 = pin.exp3(result.z[0, 3:6])
    p0 = result.z[0, :3]
    pose = np.empty((n, 6))
    for k in range(n):
        pose[k, :3] = R0.T @ (result.z[k, :3] - p0)
        pose[k, 3:] = pin.rpy.matrixToRpy(R0.T @ pin.exp3(result.z[k, 3:6]))
    return np.column_stack(
        [
            result.t,
            pose,
            result.h[:, 6:12],
            result.deflections,
            result.limit_violations.astype(float),
            *extra,
        ]
    )


def write_run_csv(system: CooperativeSystem, result: ExperimentResult, path: str | Path) -> None:
    """Write the generic CSV of a run (see the module docstring)."""
    table = run_table(system, result)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(run_columns(system, result))
        k = 13 + system.fmodel.n_e  # the limit_violations column, an integer
        for row in table:
            w.writerow(
                [*(repr(float(x)) for x in row[:k]), int(row[k])]
                + [repr(float(x)) for x in row[k + 1 :]]
            )


def _spring_groups(system: CooperativeSystem) -> list[tuple[str, list[int]]]:
    """Spring columns grouped by flexible link: ``[(link label, [e indices])]``."""
    groups: dict[str, list[int]] = {}
    for k, s in enumerate(system.fmodel.springs):
        groups.setdefault(s.link, []).append(k)
    return list(groups.items())


#: Line styles of the overlaid runs, in turn.
_RUN_LINE_STYLES = ("-", "--", ":", "-.")

#: (y label, columns of :func:`run_table`, component names) of the four task panels.
_TASK_PANELS = (
    ("object position [m]", slice(1, 4), ("x", "y", "z")),
    ("object orientation [rad]", slice(4, 7), ("roll", "pitch", "yaw")),
    ("internal force [N]", slice(7, 10), ("F_rx", "F_ry", "F_rz")),
    ("internal moment [N m]", slice(10, 13), ("N_rx", "N_ry", "N_rz")),
)


def plot_run(
    system: CooperativeSystem,
    results: dict,
    title: str,
    path: str | Path | None = None,
    target_wrench=None,
):
    """Figure of one or more runs of ``system``: task panels and one panel per flexible link.

    Every panel has its legend to its right, outside the data: the components,
    and the references dashed in the components' colours: the desired position
    (from the run's ``motion_target``, in the initial object frame like the
    measured one), the held initial orientation (0) and the target internal
    force and moment. Deflections are in mm.

    Args:
        system: The pair.
        results: ``{label: ExperimentResult}`` (or compliant results).
        title: Figure title (the configuration's name).
        path: PNG file to write (optional; no pyplot then).
        target_wrench: Desired internal force/moment ``(6,)`` [N, N m], drawn dashed.

    Returns:
        The matplotlib figure.
    """
    groups = _spring_groups(system)
    n_panels = 4 + len(groups)
    fig, axes = _run_figure((n_panels + 1) // 2, path)
    flat = axes.flat
    tables = {label: run_table(system, r) for label, r in results.items()}
    first = getattr(next(iter(results.values())), "base", next(iter(results.values())))
    references = _run_references(first, target_wrench)
    for p, (label, columns, names) in enumerate(_TASK_PANELS):
        ax = next(flat)
        _draw_task_panel(ax, tables, columns, names)
        if references.get(p) is not None:
            _draw_references(ax, first.t, references[p], names, "desired" if p < 2 else "target")
        _finish_panel(ax, label)
    for link, idx in groups:
        ax = next(flat)
        _draw_deflection_panel(ax, system, tables, idx)
        _finish_panel(ax, f"{link}\ndeflection [mm]")
    for ax in flat:
        ax.set_visible(False)
    _label_time_axes(axes, n_panels)
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


def _run_figure(n_rows: int, path):
    """A figure of ``n_rows`` x 2 panels sharing t, constrained layout (no pyplot with a path).

    Args:
        n_rows: Rows of panels.
        path: The PNG file to write, or None (then pyplot's figure).

    Returns:
        ``(figure, axes)``, the axes ``(n_rows, 2)``.
    """
    size = (13, 2.3 * n_rows + 0.8)
    if path is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=size, layout="constrained")
        FigureCanvasAgg(fig)
        return fig, fig.subplots(n_rows, 2, sharex=True, squeeze=False)
    import matplotlib.pyplot as plt

    return plt.subplots(n_rows, 2, figsize=size, sharex=True, squeeze=False, layout="constrained")


def _run_references(first, target_wrench) -> dict:
    """The dashed references of the task panels, by panel index.

    Args:
        first: The first run's :class:`ExperimentResult` (its desired position).
        target_wrench: Desired internal force/moment ``(6,)`` [N, N m], or None.

    Returns:
        ``{0: desired position (N, 3) [m] or None, 1: held orientation (3,) [rad]}``,
        and with ``target_wrench`` ``2: force (3,) [N], 3: moment (3,) [N m]``.
    """
    references = {0: _desired_position(first), 1: np.zeros(3)}  # orientation held
    if target_wrench is not None:
        w = np.asarray(target_wrench, float)
        references[2], references[3] = w[:3], w[3:]
    return references


def _draw_task_panel(ax, tables: dict, columns: slice, names: tuple) -> None:
    """Three components of every run, one colour per component, one line style per run.

    Args:
        ax: The panel.
        tables: ``{run label: run_table}``.
        columns: The components' columns of the tables.
        names: The components' names (legend).
    """
    for i, (run, tab) in enumerate(tables.items()):
        for c, name in enumerate(names):
            ax.plot(
                tab[:, 0], tab[:, columns][:, c], _RUN_LINE_STYLES[i % 4], color=f"C{c}", lw=1.2,
                label=f"{name} ({run})" if len(tables) > 1 else name,
            )  # fmt: skip


def _draw_references(ax, t, ref, names: tuple, what: str) -> None:
    """The components' references dashed in their colours.

    Args:
        ax: The panel.
        t: The first run's sample times ``(N,)`` [s].
        ref: Per sample ``(N, 3)`` or constant ``(3,)`` references [m, rad, N or N m].
        names: The components' names (legend).
        what: ``"desired"`` or ``"target"`` (legend).
    """
    for c, name in enumerate(names):
        y = ref[:, c] if np.ndim(ref) == 2 else np.full_like(t, ref[c])
        ax.plot(t, y, color=f"C{c}", ls=(0, (4, 2)), lw=0.9, label=f"{name} {what}")


def _draw_deflection_panel(ax, system: CooperativeSystem, tables: dict, idx: list) -> None:
    """One flexible link's spring deflections [mm] of every run (legend: the first run's).

    Args:
        ax: The panel.
        system: The pair (its spring joints' names).
        tables: ``{run label: run_table}``.
        idx: The link's springs, indices into ``e``.
    """
    for i, tab in enumerate(tables.values()):
        for c, k in enumerate(idx):
            name = system.fmodel.springs[k].joint
            ax.plot(
                tab[:, 0], 1e3 * tab[:, 13 + k], _RUN_LINE_STYLES[i % 4], color=f"C{c}", lw=1.2,
                label=name if i == 0 else None,
            )  # fmt: skip


def _finish_panel(ax, label: str) -> None:
    """A panel's y label, grid and legend (to its right, outside the data)."""
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)


def _label_time_axes(axes, n_panels: int) -> None:
    """``t [s]`` under the bottom row, and under the right column's last panel if odd."""
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if n_panels % 2:
        axes[-2, 1].xaxis.set_tick_params(labelbottom=True)
        axes[-2, 1].set_xlabel("t [s]")


def _desired_position(result) -> np.ndarray | None:
    """The desired object position in the initial object frame, ``(N, 3)`` [m] (or None)."""
    if result.motion_target is None:
        return None
    R0 = pin.exp3(result.z[0, 3:6])
    return (result.motion_target - result.z[0, :3]) @ R0
