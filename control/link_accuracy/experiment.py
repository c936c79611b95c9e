"""The section-6 experiment with each link model (``flexarm validate --experiment``, ADAM only).

The paper law's run on the ADAM pair in each model: the peak tip deflections
(the eight CSV columns) and :math:`{}^aF_{rx}` over the last second against the
finest ``precise`` model of the list (N = 20 by default; the last model if there
is none), and the measured cost per physics step [s] (its reference the
``paper`` model's, its error NaN: a cost is no error). Long: the 6 s run of
``precise`` N = 20 takes about a minute and 1.3 GB; ``--quick`` runs 1.5 s.
"""

from __future__ import annotations

import time

import numpy as np

from flexarm.adam.params import PARAMS, AdamParams
from flexarm.control.link_accuracy.rows import ValidationRow, row
from flexarm.control.link_accuracy.variants import MODELS, LinkVariant, as_variant

__all__ = ["experiment_rows"]


def _run(params, v: LinkVariant, exp, progress: bool):
    """``(peak deflections [m], F_rx over the last second [N], wall time per step [s])``."""
    from flexarm.adam.system import adam_system
    from flexarm.control.scenario.run import run_experiment

    system = adam_system(params, model=v.model, segments=v.segments, torsion=v.torsion)
    start = time.perf_counter()
    r = run_experiment(system, "paper", exp, progress=progress)
    wall = time.perf_counter() - start
    steps = (len(r.t) - 1) * exp.steps_per_sample()
    last = r.t >= r.t[-1] - 1.0
    peaks = np.max(np.abs(r.report[:, 7:]), axis=0)
    return peaks, float(r.column("F_rx")[last].mean()), wall / steps


def experiment_rows(
    params: AdamParams = PARAMS, models=MODELS, experiment=None, progress: bool = False
) -> list[ValidationRow]:
    """Section 4: the section-6 experiment (paper law) with each model (module docstring).

    Args:
        params: ADAM parameters.
        models: The link variants.
        experiment: The scenario (default: the paper's 6 s experiment).
        progress: Show each run's progress bar.
    """
    from flexarm.control.scenario.run import CSV_COLUMNS, Experiment

    exp = experiment or Experiment()
    measured = {v: _run(params, v, exp, progress) for v in map(as_variant, models)}
    precise = [k for k in measured if k.model == "precise"]
    ref_key = max(precise, key=lambda k: k.segments) if precise else next(reversed(measured))
    ref = measured[ref_key]
    base = measured.get(LinkVariant("paper"), next(iter(measured.values())))
    rows = []
    for v, (peaks, frx, cost) in measured.items():
        label = v.label
        for col, p, p_ref in zip(CSV_COLUMNS[7:], peaks, ref[0], strict=True):
            rows.append(row("experiment", "paper law", f"peak |{col}|", label, p, p_ref, "m"))
        rows.append(row("experiment", "paper law", "F_rx last 1 s", label, frx, ref[1], "N"))
        rows.append(
            row("experiment", "paper law", "cost per step", label, cost, base[2], "s", error=False)
        )
    return rows
