"""``flexarm validate``: every link model against beam theory and the precise model.

Three sections, for ``paper``, ``beam``, ``beam2`` and ``precise`` with
N = 5, 10, 20 segments (:mod:`flexarm.links`):

1. **Single clamped links** (ADAM links 3 and 5, steel rods of Table 1's
   diameters, tip mass = Table 1 mass minus the rod's): first bending frequency
   against the exact Euler–Bernoulli frequency equation with a tip mass, tip
   deflection under 10 N against :math:`Fl^3/3EI`, gravity sag against the
   closed form for distributed plus tip mass, tip twist under 1 N m against
   :math:`Tl/GJ` (the lumped models have no torsion: error -100 %).
2. **The ADAM arm with its joints locked**, straight (all joints 0) and at the
   experiment's posture: the first four natural frequencies, each model's error
   against ``precise`` with N = 20.
3. **The section-6 experiment** (paper law) with each model: peak tip
   deflections, :math:`{}^aF_{rx}` in the last second and the cost per physics
   step, errors against ``precise`` with N = 20.

The table is a list of :class:`ValidationRow`; :func:`write_validation` writes
``validate.csv`` and ``validate.png``.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexarm.adam.arm import adam_arm_model, adam_arm_specs
from flexarm.adam.params import PARAMS, AdamParams
from flexarm.mechanics import locked_joint_modes, static_equilibrium

from .clamped import clamped_link_model, clamped_link_reference, clamped_link_response

__all__ = [
    "MODELS",
    "ValidationRow",
    "arm_rows",
    "experiment_rows",
    "single_link_rows",
    "validate",
    "write_validation",
]

#: (model, segments) compared by ``flexarm validate``; the last one is the reference.
MODELS = (
    ("paper", 10),
    ("beam", 10),
    ("beam2", 10),
    ("precise", 5),
    ("precise", 10),
    ("precise", 20),
)
_REFERENCE = ("precise", 20)


class ValidationRow(NamedTuple):
    """One line of the validation table.

    Attributes:
        section: ``"link"``, ``"arm"`` or ``"experiment"``.
        case: What is measured on (``"link3"``, ``"straight"``, ...).
        quantity: The quantity (``"f1"``, ``"tip_deflection"``, ...).
        model: Link model name, with the segment count for ``precise``.
        value: The model's value (SI, see ``unit``).
        reference: The reference value (closed form or ``precise`` N = 20).
        error: ``value / reference - 1`` [-].
        unit: Unit of ``value``.
    """

    section: str
    case: str
    quantity: str
    model: str
    value: float
    reference: float
    error: float
    unit: str


def _label(model: str, segments: int) -> str:
    return f"{model}{segments}" if model == "precise" else model


def _row(section, case, quantity, label, value, reference, unit) -> ValidationRow:
    err = value / reference - 1.0 if reference != 0.0 else float("nan")
    return ValidationRow(
        section, case, quantity, label, float(value), float(reference), float(err), unit
    )


def single_link_rows(params: AdamParams = PARAMS, models=MODELS) -> list[ValidationRow]:
    """Section 1: single clamped links against the Euler–Bernoulli closed forms."""
    rows = []
    units = {"frequency": "Hz", "tip_deflection": "m", "tip_twist": "rad", "sag": "m"}
    for spec in adam_arm_specs(params, model="precise"):
        ref = clamped_link_reference(spec)
        for model, n in models:
            got = clamped_link_response(clamped_link_model(spec, model, n))
            for key, unit in units.items():
                rows.append(
                    _row(
                        "link",
                        spec.link,
                        key,
                        _label(model, n),
                        getattr(got, key),
                        getattr(ref, key),
                        unit,
                    )
                )
    return rows


def _arm_frequencies(model, n, posture, params, count=4):
    fm = adam_arm_model(params, model=model, segments=n)
    q = fm.neutral()
    q[fm.theta_idx_v] = posture
    q = static_equilibrium(fm, q).q
    return locked_joint_modes(fm, q).frequencies[:count]


def arm_rows(params: AdamParams = PARAMS, models=MODELS, count: int = 4) -> list[ValidationRow]:
    """Section 2: the arm's first locked-joint frequencies against ``precise`` N = 20.

    Postures: straight (joints at 0) and the experiment's (arm 1 of the pair),
    each at its gravity equilibrium.
    """
    postures = {"straight": np.zeros(3), "posture": np.asarray(params.value("posture_arm1"))}
    rows = []
    for case, posture in postures.items():
        ref = _arm_frequencies(*_REFERENCE, posture, params, count)
        for model, n in models:
            f = (
                ref
                if (model, n) == _REFERENCE
                else _arm_frequencies(model, n, posture, params, count)
            )
            for k in range(count):
                rows.append(_row("arm", case, f"f{k + 1}", _label(model, n), f[k], ref[k], "Hz"))
    return rows


def experiment_rows(
    params: AdamParams = PARAMS, models=MODELS, experiment=None, progress: bool = False
) -> list[ValidationRow]:
    """Section 3: the section-6 experiment (paper law) with each model.

    Errors of the peak tip deflections (the eight CSV columns) and of
    :math:`F_{rx}` over the last second against the finest ``precise`` model
    in ``models`` (N = 20 by default; the last model if there is none); the
    cost per physics step [s] is reported relative to ``paper``.
    """
    from flexarm.adam.system import adam_system

    from .scenario import CSV_COLUMNS, Experiment, run_experiment

    exp = experiment or Experiment()
    measured = {}
    for model, n in models:
        system = adam_system(params, model=model, segments=n)
        start = time.perf_counter()
        r = run_experiment(system, "paper", exp, progress=progress)
        wall = time.perf_counter() - start
        steps = (len(r.t) - 1) * exp.steps_per_sample()
        last = r.t >= r.t[-1] - 1.0
        peaks = np.max(np.abs(r.report[:, 7:]), axis=0)
        measured[(model, n)] = (peaks, float(r.column("F_rx")[last].mean()), wall / steps)
    precise = [k for k in measured if k[0] == "precise"]
    ref_key = max(precise, key=lambda k: k[1]) if precise else next(reversed(measured))
    ref = measured[ref_key]
    base = measured.get(("paper", 10), next(iter(measured.values())))
    rows = []
    for (model, n), (peaks, frx, cost) in measured.items():
        label = _label(model, n)
        for col, p, p_ref in zip(CSV_COLUMNS[7:], peaks, ref[0], strict=True):
            rows.append(_row("experiment", "paper law", f"peak |{col}|", label, p, p_ref, "m"))
        rows.append(_row("experiment", "paper law", "F_rx last 1 s", label, frx, ref[1], "N"))
        rows.append(_row("experiment", "paper law", "cost per step", label, cost, base[2], "s"))
    return rows


def write_validation(rows: list[ValidationRow], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``validate.csv`` (one row per :class:`ValidationRow`) and ``validate.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = out / "validate.csv", out / "validate.png"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(ValidationRow._fields)
        for r in rows:
            w.writerow([*r[:4], repr(r.value), repr(r.reference), repr(r.error), r.unit])
    _plot(rows, png_path)
    return csv_path, png_path


def _plot(rows, path) -> None:
    from matplotlib.figure import Figure

    sections = [s for s in ("link", "arm", "experiment") if any(r.section == s for r in rows)]
    fig = Figure(figsize=(12, 3.6 * len(sections)), layout="constrained")
    axes = fig.subplots(len(sections), 1, squeeze=False)[:, 0]
    titles = {
        "link": "single clamped links vs Euler–Bernoulli closed forms",
        "arm": "ADAM arm, joints locked: natural frequencies vs precise (N = 20)",
        "experiment": "section-6 experiment (paper law) vs the finest precise model; cost vs paper",
    }
    for ax, section in zip(axes, sections, strict=True):
        sub = [r for r in rows if r.section == section]
        cases = list(dict.fromkeys((r.case, r.quantity) for r in sub))
        models = list(dict.fromkeys(r.model for r in sub))
        width = 0.8 / len(models)
        x = np.arange(len(cases))
        for i, m in enumerate(models):
            err = [
                next(
                    (abs(r.error) for r in sub if (r.case, r.quantity) == c and r.model == m),
                    np.nan,
                )
                for c in cases
            ]
            ax.bar(x + (i - len(models) / 2 + 0.5) * width, np.maximum(err, 1e-7), width, label=m)
        ax.set_yscale("log")
        ax.set_xticks(x, [f"{c}\n{q}" for c, q in cases], fontsize=7, rotation=0)
        ax.set_ylabel("|error| (ratio for cost)")
        ax.set_title(titles[section], fontsize=10)
        ax.axhline(0.01, color="k", lw=0.6, ls=":")
        ax.legend(fontsize=7, ncol=len(models))
    fig.savefig(path, dpi=110)


def format_table(rows: list[ValidationRow]) -> str:
    """The table as fixed-width text (errors in %)."""
    lines = [
        f"{'section':10s} {'case':10s} {'quantity':18s} {'model':10s} {'value':>13s} {'reference':>13s} {'error %':>9s}"
    ]
    for r in rows:
        lines.append(
            f"{r.section:10s} {r.case:10s} {r.quantity:18s} {r.model:10s} "
            f"{r.value:13.6g} {r.reference:13.6g} {100 * r.error:9.3f}"
        )
    return "\n".join(lines)


def validate(
    out_dir: str | Path = "validation",
    params: AdamParams = PARAMS,
    experiment=None,
    sections=("link", "arm", "experiment"),
    progress: bool = True,
) -> list[ValidationRow]:
    """``flexarm validate``: build the table, print it, write CSV and PNG.

    Args:
        out_dir: Output folder.
        params: ADAM parameters.
        experiment: Scenario of section 3 (default: the full 6 s experiment).
        sections: Which sections to compute.
        progress: Print the table.
    """
    rows = []
    if "link" in sections:
        rows += single_link_rows(params)
    if "arm" in sections:
        rows += arm_rows(params)
    if "experiment" in sections:
        rows += experiment_rows(params, experiment=experiment)
    write_validation(rows, out_dir)
    if progress:
        print(format_table(rows))
        print(f"wrote {Path(out_dir) / 'validate.csv'}, {Path(out_dir) / 'validate.png'}")
    return rows
