"""Figures: the paper's Fig. 8 layout."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIG8_PANELS", "RUN_STYLES", "SLIP_PANELS", "plot_fig8"]


#: Line styles of the overlaid runs: the first solid and wide, the next dash-dotted and
#: dotted on top of it (dashed black stays the references').
RUN_STYLES = ("-", "-.", ":")


def _run_style(i: int) -> dict:
    """Colour, line style and width of run ``i`` (the first wide and solid, drawn under the rest)."""
    return {"color": f"C{i}", "ls": RUN_STYLES[i % len(RUN_STYLES)], "lw": 2.4 if i == 0 else 1.3}


#: (column, label, reference index or None, scale) of the ten panels, in the paper's
#: order; the value drawn is ``scale`` times the CSV column (deflections in mm, as in
#: the generic figure).
FIG8_PANELS = (
    ("x_a", "(a) $^0x_a$ [m]", None, 1.0),
    ("F_rx", "(b) $^aF_{rx}$ [N]", 1, 1.0),
    ("y_a", "(c) $^0y_a$ [m]", 0, 1.0),
    ("F_ry", "(d) $^aF_{ry}$ [N]", None, 1.0),
    ("gamma_a", r"(e) $^0\gamma_a$ [rad]", None, 1.0),
    ("N_rz", "(f) $^aN_{rz}$ [N m]", 2, 1.0),
    ("delta_y13", r"(g) $\delta_{y13}$ [mm]", None, 1e3),
    ("delta_y15", r"(h) $\delta_{y15}$ [mm]", None, 1e3),
    ("delta_y23", r"(i) $\delta_{y23}$ [mm]", None, 1e3),
    ("delta_y25", r"(j) $\delta_{y25}$ [mm]", None, 1e3),
)

#: (columns, label, scale) of the two extra panels of a compliant grasp (both hands each).
SLIP_PANELS = (
    (("slip_1", "slip_2"), "(k) slip at hands 1, 2 [mm]", 1e3),
    (("F_n1", "F_n2"), "(l) normal force $F_{n1}, F_{n2}$ [N]", 1.0),
)

#: Title of Fig. 8 when none is given (``flexarm reproduce``'s rigid nonlinear run).
FIG8_TITLE = "ADAM pair, section-6 experiment (flexarm lumped model)"


def _figure(n_rows: int, size, path):
    """A figure of ``n_rows`` x 2 panels (no pyplot when writing a file), constrained layout."""
    if path is not None:
        # No pyplot: writing a file must not switch the user's interactive backend.
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=size, layout="constrained")
        FigureCanvasAgg(fig)
        return fig, fig.subplots(n_rows, 2, sharex=True)
    import matplotlib.pyplot as plt

    return plt.subplots(n_rows, 2, figsize=size, sharex=True, layout="constrained")


#: Smallest y span of a panel, so that 1e-16 noise is not blown up to full height [m, rad, N].
_MIN_SPAN = {"x_a": 2e-3, "y_a": 2e-3, "gamma_a": 2e-2, "F_ry": 0.2}


def plot_fig8(results: dict, path: str | Path | None = None, title: str | None = None):
    """Ten panels like the paper's Fig. 8; all runs overlaid (:data:`RUN_STYLES`), references dashed.

    One legend for the figure, below the panels (it covers no data): the runs,
    the references, and with the compliant grasp the hands. Runs of the
    compliant grasp (:mod:`flexarm.control.scenario.compliant`) add a row with
    :data:`SLIP_PANELS`: each run in its colour and line style, as in the
    other panels, hand 2 with round markers. A run whose object was lost (its
    last ``held`` is 0) gets a vertical line "object lost" on every panel and
    the title says so.

    Args:
        results: ``{label: ExperimentResult}``.
        path: PNG file to write (optional).
        title: Figure title (default :data:`FIG8_TITLE`).

    Returns:
        The matplotlib figure.
    """
    compliant = any(hasattr(r, "contact") for r in results.values())
    n_rows, size = (6, (11, 15.5)) if compliant else (5, (11, 13))
    fig, axes = _figure(n_rows, size, path)
    for ax, panel in zip(
        axes.flat[len(FIG8_PANELS) :], SLIP_PANELS if compliant else (), strict=False
    ):
        _draw_slip_panel(ax, results, *panel)
    for ax, panel in zip(axes.flat, FIG8_PANELS, strict=False):
        _draw_panel(ax, results, *panel)
    lost = _lost(results)
    for ax in axes.flat:
        for name, t_lost in lost:
            ax.axvline(t_lost, color="r", lw=0.8, ls=(0, (1, 1)), label=f"object lost ({name})")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    _figure_legend(fig, axes)
    title = FIG8_TITLE if title is None else title
    if lost:
        title += "\nOBJECT LOST: " + ", ".join(f"{n} law at t = {t:.3f} s" for n, t in lost)
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _draw_slip_panel(ax, results: dict, cols: tuple, label: str, scale: float) -> None:
    """One of :data:`SLIP_PANELS`: both hands of every compliant run (hand 2 with markers).

    Args:
        ax: The panel.
        results: ``{label: result}`` (the runs without ``contact`` are skipped).
        cols: The two hands' compliant columns.
        label: The y label.
        scale: Drawn value per column value (1e3: m to mm) [-].
    """
    for i, (name, r) in enumerate(results.items()):
        if hasattr(r, "contact"):
            for hand, col in enumerate(cols):
                ax.plot(
                    r.t,
                    scale * r.column(col),
                    **_run_style(i),
                    marker="o" if hand else None,
                    markevery=max(1, r.t.size // 12),
                    ms=4,
                    label=f"{name}, hand 2 (markers)" if hand else name,
                    zorder=2 + i,
                )
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _draw_panel(ax, results: dict, col: str, label: str, ref, scale: float) -> None:
    """One of :data:`FIG8_PANELS`: every run, the reference dashed, at least :data:`_MIN_SPAN` high.

    Args:
        ax: The panel.
        results: ``{label: result}``.
        col: The CSV column drawn.
        label: The y label.
        ref: The column of the first run's ``references`` drawn dashed, or None
            (then ``x_a`` and ``gamma_a`` are held at their first value, ``F_ry`` at 0).
        scale: Drawn value per column value (1e3: m to mm) [-].
    """
    for i, (name, r) in enumerate(results.items()):
        # Where the runs coincide (positions, the yaw) the wide solid first run
        # stays visible under the dash-dotted one drawn on top of it.
        ax.plot(
            r.t,
            scale * r.column(col),
            **_run_style(i),
            label=name,
            zorder=2 + i,
        )
    first = next(iter(results.values()))
    if ref is not None:
        ax.plot(first.t, first.references[:, ref], "k--", lw=1.0, label="reference")
    elif col in ("x_a", "gamma_a", "F_ry"):
        ax.plot(
            first.t,
            np.full_like(first.t, first.column(col)[0] if col != "F_ry" else 0.0),
            "k--",
            lw=1.0,
            label="reference",
        )
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    if col in _MIN_SPAN:
        lo, hi = ax.get_ylim()
        mid, half = 0.5 * (lo + hi), max(0.5 * (hi - lo), 0.5 * _MIN_SPAN[col])
        ax.set_ylim(mid - half, mid + half)


def _figure_legend(fig, axes) -> None:
    """One legend below the panels with every distinct label of every panel."""
    handles = {}
    for ax in axes.flat:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, h)
    fig.legend(
        handles.values(),
        handles.keys(),
        loc="outside lower center",
        ncol=min(len(handles), 4),
        fontsize=8,
    )


def _lost(results: dict) -> list[tuple[str, float]]:
    """``(label, time)`` of the runs whose object was lost (compliant grasp)."""
    return [
        (name, float(r.t[-1]))
        for name, r in results.items()
        if hasattr(r, "contact") and r.column("held")[-1] < 0.5
    ]
