"""``sweep.png``: a heat map over two grid axes and a line plot along one.

With two or more axes the figure has a heat map of a metric over the first two
axes (at the first value of any further axes) and a line plot of the metric
along the first axis, one line per value of the second; with one axis only the
line plot. Unstable points are grey cells with a red cross in the heat map and
red crosses at the bottom of the line plot. Axis values are drawn at equal
spacing in sorted order (a grid need not be uniform). ``mark`` places a star
at given values, e.g. the paper's choice ``{"K_hp": 0.4, "K_zp": 4.0}``.

Metrics: ``"F_rx_error"`` is drawn as :math:`|F_{rx} - F_d| / |F_d|` in % of the
target; any other metric column is drawn as it is.

Names are typeset (``K_hp`` as :math:`K_{hp}`, ``object_mass`` as "object
mass") with their units (from :class:`~flexarm.control.scenario.experiment.Experiment`'s
docstring). The lines of the line plot differ in marker and line style as well
as colour, the first drawn widest, so that equal lines stay visible; its y axis
is on the right (the colour bar's label, the same text, is on the heat map's
right). Legends sit outside the data.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from flexarm.control.sweep.metrics import METRIC_NAMES
from flexarm.exceptions import InvalidInputError

__all__ = ["axis_label", "check_metric", "metric_values", "plot_sweep"]

_LABELS = {
    "F_rx_error": "$|F_{rx} - F_d|$ [% of $F_d$]",
    "F_rx_settling_time": "$F_{rx}$ 2 % settling time [s]",
    "F_rx_last": "$F_{rx}$, last second [N]",
    "N_rz_last": "$N_{rz}$, last second [N m]",
    "peak_deflection": "peak deflection [m]",
    "F_rx_overshoot": "$F_{rx}$ overshoot [-]",
}
#: Units of the grid names that are not Experiment fields.
_UNITS = {"object_mass": "kg", "stiffness_scale": "-"}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_LINESTYLES = ("-", "--", "-.", ":")


def _unit(name: str) -> str:
    """The unit of a grid name, from :class:`Experiment`'s docstring (``[1/s]``)."""
    import inspect
    import re

    from flexarm.control.scenario.experiment import Experiment

    if name in _UNITS:
        return _UNITS[name]
    doc = inspect.getdoc(Experiment) or ""
    m = re.search(rf"^\s*{re.escape(name)}:[^\[]*\[([^\]]+)\]", doc, flags=re.M)
    return m.group(1) if m else "-"


def axis_label(name: str, with_unit: bool = True) -> str:
    """``K_hp`` -> ``$K_{hp}$ [-]``; ``object_mass`` -> ``object mass [kg]``."""
    parts = name.split("_")
    if len(parts) == 2 and len(parts[0]) == 1:
        text = f"${parts[0]}_{{{parts[1]}}}$"
    else:
        text = " ".join(parts)
    return f"{text} [{_unit(name)}]" if with_unit else text


_PLOTTABLE = tuple(n for n in METRIC_NAMES if n not in ("stable", "reason"))


def check_metric(metric: str) -> str:
    """Return ``metric`` if the figure can draw it, else raise :class:`InvalidInputError`."""
    if metric not in _PLOTTABLE:
        raise InvalidInputError("metric", metric, f"one of {_PLOTTABLE}")
    return metric


def metric_values(sweep, metric: str) -> np.ndarray:
    """The drawn quantity per point (NaN where unstable)."""
    check_metric(metric)
    values = sweep.column(metric).astype(float)
    if metric == "F_rx_error":
        target = sweep.column("F_rx_last") - values
        values = 100.0 * np.abs(values) / np.abs(target)
    values[~sweep.column("stable").astype(bool)] = np.nan
    return values


def _position(sorted_values, x) -> float:
    """Where ``x`` falls on the equally spaced cells of ``sorted_values`` (interpolated) [-]."""
    return float(np.interp(x, sorted_values, np.arange(len(sorted_values))))


def plot_sweep(
    sweep,
    path: str | Path | None = None,
    metric: str = "F_rx_error",
    mark: Mapping[str, float] | None = None,
    mark_label: str = "marked",
    title: str | None = None,
):
    """Draw a :class:`~flexarm.control.sweep.driver.SweepResult` (see the module docstring).

    Args:
        sweep: The sweep.
        path: PNG file to write (nothing written if None).
        metric: The quantity drawn.
        mark: Values to mark with a star, by axis name (only the drawn axes count).
        mark_label: Legend text of the star.
        title: Figure title (default: law and model).

    Returns:
        The :class:`matplotlib.figure.Figure`.
    """
    from matplotlib.figure import Figure

    values, stable = _drawn_slice(sweep, metric)
    label = _LABELS.get(metric, metric)
    two = len(sweep.grid.shape) >= 2
    fig = Figure(figsize=(11.0 if two else 6.0, 4.5), layout="constrained")
    axes = fig.subplots(1, 2 if two else 1, squeeze=False)[0]
    if two:
        series = _draw_heat_map(fig, axes[0], sweep, values, stable, label, mark, mark_label)
    else:
        series = [(None, values, stable)]
    _draw_lines(axes[-1], sweep, series)
    _finish_line_plot(axes[-1], sweep, label, two, mark, mark_label)
    fig.suptitle(title or _default_title(sweep))
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _drawn_slice(sweep, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """The metric and the stable flags over the first two axes, in grid order.

    Further axes are held at their first value.

    Args:
        sweep: The sweep.
        metric: The quantity drawn.

    Returns:
        ``(values, stable)``, each of the grid's first one or two axes' shape
        (values in the metric's drawn unit, NaN where unstable).
    """
    shape = sweep.grid.shape
    values = metric_values(sweep, metric).reshape(shape)
    stable = sweep.column("stable").astype(bool).reshape(shape)
    index = tuple(slice(None) if k < 2 else 0 for k in range(len(shape)))
    return values[index], stable[index]


def _sorted_axis(sweep, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid axis ``k``'s values (in grid order) and the order that sorts them."""
    values = np.asarray(sweep.grid.axes[k].values)
    return values, np.argsort(values)


def _draw_heat_map(fig, ax, sweep, values, stable, label, mark, mark_label) -> list[tuple]:
    """The heat map over the first two axes, at equal spacing in sorted order.

    Unstable points are grey cells with a red cross; ``mark`` puts a star at
    its values of both axes.

    Args:
        fig: The figure (for the colour bar).
        ax: The heat map's axes.
        sweep: The sweep.
        values: The drawn metric over the first two axes (NaN where unstable).
        stable: The stable flags over the first two axes.
        label: The metric's label (the colour bar's).
        mark: Values to mark with a star, by axis name, or None.
        mark_label: Legend text of the star.

    Returns:
        The line plot's series ``[(legend label, values, stable)]``: one per
        value of the second axis (the first 8 in sorted order), along the first.
    """
    names = sweep.grid.names
    a0, order0 = _sorted_axis(sweep, 0)
    a1, order1 = _sorted_axis(sweep, 1)
    v = values[np.ix_(order0, order1)]
    s = stable[np.ix_(order0, order1)]
    mesh = ax.pcolormesh(np.ma.masked_invalid(v.T), cmap="viridis", shading="flat")
    ax.set_facecolor("0.8")
    fig.colorbar(mesh, ax=ax, label=label)
    iu, ju = np.nonzero(~s)
    if iu.size:
        ax.scatter(iu + 0.5, ju + 0.5, marker="x", color="red", s=40, label="unstable")
    ax.set_xticks(np.arange(len(a0)) + 0.5, [f"{x:g}" for x in a0[order0]], rotation=45)
    ax.set_yticks(np.arange(len(a1)) + 0.5, [f"{x:g}" for x in a1[order1]])
    ax.set_xlabel(axis_label(names[0]))
    ax.set_ylabel(axis_label(names[1]))
    if mark and names[0] in mark and names[1] in mark:
        x = _position(a0[order0], mark[names[0]]) + 0.5
        y = _position(a1[order1], mark[names[1]]) + 0.5
        ax.scatter(
            [x],
            [y],
            marker="*",
            s=250,
            color="white",
            edgecolor="black",
            label=mark_label,
            zorder=5,
        )
    if iu.size or mark:
        ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2, fontsize="small")
    return [
        (f"{axis_label(names[1], False)} = {a1[j]:g}", values[:, j], stable[:, j])
        for j in order1[:8]
    ]


def _draw_lines(line_ax, sweep, series) -> None:
    """The metric along the first axis, one line per series, unstable points red crosses.

    The lines differ in marker, line style and colour, the first drawn widest
    (equal lines stay visible); the crosses sit at the bottom of the axes.

    Args:
        line_ax: The line plot's axes.
        sweep: The sweep.
        series: ``[(legend label or None, values, stable)]`` along the first axis,
            in grid order.
    """
    a0, order0 = _sorted_axis(sweep, 0)
    for k, (name, y, st) in enumerate(series):
        line_ax.plot(
            a0[order0],
            y[order0],
            marker=_MARKERS[k % len(_MARKERS)],
            ls=_LINESTYLES[k % len(_LINESTYLES)],
            ms=7 - 0.5 * k,
            lw=2.6 - 0.25 * k,
            mfc="none",
            label=name,
            zorder=2 + k,
        )
        bad = a0[order0][~st[order0]]
        if bad.size:
            line_ax.scatter(
                bad,
                np.zeros_like(bad),
                marker="x",
                color="red",
                transform=line_ax.get_xaxis_transform(),
                clip_on=False,
            )


def _finish_line_plot(line_ax, sweep, label: str, two: bool, mark, mark_label: str) -> None:
    """The line plot's mark (one axis only), limits, labels, grid and legend.

    Args:
        line_ax: The line plot's axes.
        sweep: The sweep.
        label: The metric's label (the y axis').
        two: Whether a heat map is drawn too (then the y axis is on the right).
        mark: Values to mark, by axis name, or None (a dashed vertical line with one axis).
        mark_label: Legend text of the mark.
    """
    names = sweep.grid.names
    a0 = np.asarray(sweep.grid.axes[0].values)
    if not two and mark and names[0] in mark:
        line_ax.axvline(mark[names[0]], color="black", ls="--", lw=0.8, label=mark_label)
    lo, hi = float(a0.min()), float(a0.max())
    pad = 0.05 * (hi - lo) if hi > lo else 0.5 * max(abs(lo), 1.0)
    line_ax.set_xlim(lo - pad, hi + pad)  # unstable ends of the axis stay in view
    line_ax.set_xlabel(axis_label(names[0]))
    line_ax.set_ylabel(label)
    if two:  # the colour bar on the heat map's right carries the same label
        line_ax.yaxis.set_label_position("right")
        line_ax.yaxis.tick_right()
    line_ax.grid(True, alpha=0.3)
    if two or mark:
        line_ax.legend(fontsize="small", loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2)


def _default_title(sweep) -> str:
    """``sweep: law ..., model ...; N points, M unstable (red x)``."""
    n_bad = int(np.sum(~sweep.column("stable").astype(bool)))
    return (
        f"sweep: law {sweep.law}, model {sweep.model}; "
        f"{len(sweep.points)} points, {n_bad} unstable (red x)"
    )
