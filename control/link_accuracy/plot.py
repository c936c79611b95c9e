"""``validate.png``: each section's errors as bars, one colour per model in every panel.

The error panels (single links, the arm's modes, the experiment) draw
:math:`|value/reference - 1|` on a log scale, one group of bars per case and
quantity; the arm's panel draws only the frequencies ``f<k>`` (the overlaps and
strain-energy shares are in ``validate.csv``), so its groups stay few enough to
label. An error that is exactly 0 draws no bar but a "0" at the axis floor; a
quantity a model does not have (NaN: twist without torsion, a cost) draws
nothing. The cost panel draws each model's ``nv``. A model keeps its colour
across panels (:func:`model_colours`); each panel's legend, with the dotted 1 %
line, sits to the right of it, outside the bars.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["model_colours", "plot_validation"]

_TITLES = {
    "link": "single clamped links vs Euler–Bernoulli closed forms",
    "arm": "the arm, joints locked: natural frequencies vs the reference, modes paired by character",
    "experiment": "section-6 experiment (paper law) vs the finest precise model",
    "cost": "cost: coordinates nv of the arm in each model",
}
_FLOOR = 1e-7


def model_colours(models) -> dict[str, tuple]:
    """A distinct colour per model, in the order given (``tab10``, ``tab20`` beyond 10)."""
    from matplotlib import colormaps

    models = list(dict.fromkeys(models))
    cmap = colormaps["tab10" if len(models) <= 10 else "tab20"]
    return {m: cmap(i % cmap.N) for i, m in enumerate(models)}


def _error_panel(ax, sub, colours) -> list:
    """Bars of ``|error|`` per (case, quantity) group; the legend handles of the models drawn."""
    from matplotlib.patches import Patch

    cases = list(dict.fromkeys((r.case, r.quantity) for r in sub))
    models = list(dict.fromkeys(r.model for r in sub))
    width = 0.8 / len(models)
    x = np.arange(len(cases))
    index = {(r.case, r.quantity, r.model): abs(r.error) for r in sub}
    for i, m in enumerate(models):
        err = np.array([index.get((*c, m), np.nan) for c in cases])
        pos = x + (i - len(models) / 2 + 0.5) * width
        shown = np.isfinite(err) & (err > 0)
        ax.bar(pos[shown], np.maximum(err[shown], _FLOOR), width, color=colours[m])
        for xz in pos[err == 0]:  # exact: no bar at the floor
            ax.text(xz, _FLOOR, "0", ha="center", va="bottom", fontsize=7, color=colours[m])
    ax.set_yscale("log")
    ax.set_ylim(bottom=_FLOOR)
    ax.set_xticks(x, [f"{c}\n{q}" for c, q in cases], fontsize=7)
    ax.set_xlabel("case and quantity [-]")
    ax.set_ylabel("|value / reference − 1| [-]")
    return [Patch(color=colours[m], label=m) for m in models]


def _cost_panel(ax, sub, colours) -> list:
    from matplotlib.patches import Patch

    nv = [r for r in sub if r.quantity == "nv"]
    models = [r.model for r in nv]
    x = np.arange(len(models))
    ax.bar(x, [r.value for r in nv], 0.7, color=[colours[m] for m in models])
    ax.set_xticks(x, models, fontsize=7, rotation=20)
    ax.set_xlabel("link model [-]")
    ax.set_ylabel("nv [-]")
    return [Patch(color=colours[m], label=m) for m in models]


def plot_validation(rows, path: str | Path | None = None):
    """``validate.png`` (module docstring).

    Returns:
        The :class:`matplotlib.figure.Figure`.
    """
    from matplotlib.figure import Figure

    rows = [r for r in rows if r.section != "arm" or r.quantity[1:].isdigit()]
    order = ("link", "arm", "experiment", "cost")
    sections = [s for s in order if any(r.section == s for r in rows)]
    colours = model_colours(r.model for r in rows)
    fig = Figure(figsize=(13, 3.6 * len(sections)), layout="constrained")
    axes = fig.subplots(len(sections), 1, squeeze=False)[:, 0]
    for ax, section in zip(axes, sections, strict=True):
        sub = [r for r in rows if r.section == section]
        if section == "cost":
            handles = _cost_panel(ax, sub, colours)
        else:
            handles = _error_panel(ax, sub, colours)
            handles.append(ax.axhline(0.01, color="k", lw=0.6, ls=":", label="1 %"))
        ax.set_title(_TITLES[section], fontsize=10)
        ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0))
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
