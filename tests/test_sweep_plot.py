"""``sweep.png`` (flexarm.control.sweep.plot) on a hand-made sweep: what the figure shows.

Two equal lines (``K_zp = 2`` and ``K_zp = 4`` give the same errors here) must
both stay visible, the names are typeset with their units, the line plot's
label is not next to the colour bar's identical one, and no legend covers data.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from flexarm.control.sweep.plot import axis_label, plot_sweep


def _sweep():
    k_hp = (0.2, 0.4, 0.8, 1.6)
    k_zp = (2.0, 4.0, 8.0)
    axes = (SimpleNamespace(name="K_hp", values=k_hp), SimpleNamespace(name="K_zp", values=k_zp))
    grid = SimpleNamespace(names=("K_hp", "K_zp"), shape=(4, 3), axes=axes)
    khp, kzp = np.meshgrid(k_hp, k_zp, indexing="ij")
    error = 1.0 / (1.0 + khp) + 0.1 * (kzp == 8.0)  # K_zp = 2 and 4: the same line
    cols = {
        "K_hp": khp.ravel(),
        "K_zp": kzp.ravel(),
        "F_rx_error": -error.ravel(),
        "F_rx_last": 10.0 - error.ravel(),
        "stable": np.ones(12, bool),
    }
    cols["stable"][-1] = False
    return SimpleNamespace(
        grid=grid, law="paper", model="paper", points=range(12), column=lambda n: cols[n]
    )


def test_sweep_figure(figure_checks):
    fig = plot_sweep(_sweep(), mark={"K_hp": 0.4, "K_zp": 4.0}, mark_label="paper")
    heat, line, colorbar = fig.axes  # the colour bar is added after the two panels
    lines = line.get_lines()
    assert len(lines) == 3
    styles = {(ln.get_marker(), ln.get_linestyle()) for ln in lines}
    assert len(styles) == 3  # equal lines stay distinguishable
    # The line drawn first is the widest: the equal one drawn on top leaves it visible.
    assert lines[0].get_linewidth() > lines[1].get_linewidth()
    np.testing.assert_array_equal(lines[0].get_ydata(), lines[1].get_ydata())
    assert line.yaxis.get_label_position() == "right"
    assert colorbar.get_ylabel() == line.get_ylabel()
    for text in (heat.get_xlabel(), heat.get_ylabel(), line.get_xlabel()):
        assert "_" not in text.replace("_{", "") and "[" in text
    assert heat.get_xlabel() == axis_label("K_hp") == "$K_{hp}$ [-]"
    assert heat.get_ylabel() == "$K_{zp}$ [1/s]"
    assert figure_checks.legend_overlaps(fig) == []
