"""``flexarm validate``: every link model against beam theory and ``precise``, and a verdict.

On ADAM's arm (the default) or any arm (:mod:`~flexarm.control.link_accuracy.subject`),
for ``paper``, ``beam``, ``beam2`` and ``beam2c`` (each of the last three also with
``torsion``, labelled ``beam+torsion``, ...) and ``precise`` with N = 5, 10, 20
segments (:mod:`flexarm.links`), the sections of
:mod:`~flexarm.control.link_accuracy.rows` (single clamped links against the closed
forms, the arm's locked-joint modes against ``precise`` N = 20, each model's
cost), on request the section-6 experiment
(:mod:`~flexarm.control.link_accuracy.experiment`, ADAM only), and the verdict
per model (:mod:`~flexarm.control.link_accuracy.verdict`: which one to use for
this arm and what it costs).

:func:`validate` prints each step as it starts and ends (stderr), one table per
section (:mod:`~flexarm.control.link_accuracy.table`) and the verdict, and writes
``validate.csv`` (one row per :class:`ValidationRow`) and ``validate.png``
(:mod:`~flexarm.control.link_accuracy.plot`).
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

from flexarm.adam.params import PARAMS, AdamParams
from flexarm.control.link_accuracy.experiment import experiment_rows
from flexarm.control.link_accuracy.plot import plot_validation
from flexarm.control.link_accuracy.rows import (
    ValidationRow,
    arm_modes,
    arm_rows,
    buildable,
    cost_rows,
    single_link_rows,
)
from flexarm.control.link_accuracy.subject import (
    ValidatedArm,
    adam_validated_arm,
    validated_arms,
)
from flexarm.control.link_accuracy.table import format_report_sections, format_table
from flexarm.control.link_accuracy.variants import MODELS, REFERENCE, LinkVariant
from flexarm.control.link_accuracy.verdict import TOLERANCE, format_verdicts, verdicts
from flexarm.exceptions import InvalidInputError

__all__ = [
    "DEFAULT_SECTIONS",
    "MODELS",
    "LinkVariant",
    "ValidationRow",
    "arm_modes",
    "arm_rows",
    "experiment_rows",
    "format_table",
    "plot_validation",
    "single_link_rows",
    "validate",
    "write_validation",
]

#: The sections of ``flexarm validate`` without ``--experiment``.
DEFAULT_SECTIONS = ("link", "arm", "cost")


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
    plot_validation(rows, png_path)
    return csv_path, png_path


class _Steps:
    """Progress on stderr: each step as it starts, and its time when it ends."""

    def __init__(self, total: int, show: bool):
        self.total, self.show, self.done = total, show, 0

    def run(self, what: str, fn, *args, **kwargs):
        self.done += 1
        start = time.perf_counter()
        if self.show:
            print(f"[{self.done}/{self.total}] {what} ...", file=sys.stderr, flush=True)
        out = fn(*args, **kwargs)
        if self.show:
            took = time.perf_counter() - start
            print(f"[{self.done}/{self.total}] {what}: {took:.1f} s", file=sys.stderr, flush=True)
        return out


def _arms(arm, params) -> list[ValidatedArm]:
    if arm is None:
        return [adam_validated_arm(params)]
    if isinstance(arm, ValidatedArm):
        return [arm]
    return validated_arms(arm)


def _arm_sections(v: ValidatedArm, models, sections, steps: _Steps) -> list[ValidationRow]:
    """The rows of one arm: its links, modes and cost, as asked."""
    rows, built = [], {}
    names = f"{len(v.stations)} link(s) x {len(buildable(v, models))} models"
    if "link" in sections:
        rows += steps.run(f"{v.label}: single clamped links ({names})", single_link_rows, v, models)
    if "arm" in sections:
        what = f"{v.label}: locked-joint modes at {', '.join(n for n, _ in v.postures)}"
        rows += steps.run(what, arm_rows, v, models, built=built)
    if "cost" in sections:
        rows += steps.run(f"{v.label}: cost per model", cost_rows, v, models, built=built)
    return rows


def _not_built(v: ValidatedArm, models) -> list[str]:
    """One line per reason some of ``models`` cannot be built for ``v``."""
    reasons: dict[str, list[str]] = {}
    for m in models:
        why = v.unbuildable(m)
        if why:
            reasons.setdefault(why, []).append(LinkVariant(*m).label)
    return [f"not built: {', '.join(labels)}: {why}" for why, labels in reasons.items()]


def _report(v: ValidatedArm, rows, models, tolerance) -> list[str]:
    """The printed sections and verdict of one arm."""
    head = f"== {v.label}: {len(models)} link models, reference {REFERENCE.label} =="
    out = ["\n".join([head, *_not_built(v, models)])]
    out += format_report_sections(rows, v.label)
    found = verdicts(rows, tolerance, REFERENCE.label)
    if found:
        head = (
            f"verdict: the first modes at {', '.join(n for n, _ in v.postures)} against "
            f"{REFERENCE.label}, within {100 * tolerance:g} % and of the same character"
        )
        out.append(head + "\n" + format_verdicts(found, v.label, tolerance))
    elif "arm" in {r.section for r in rows} or v.unbuildable(REFERENCE):
        out.append(
            f"no verdict: {REFERENCE.label} cannot be built for {v.label} "
            f"({v.unbuildable(REFERENCE)}); give each [[link]] a diameter (with density or "
            "mass_per_length) to compare the link models"
        )
    return out


def validate(
    out_dir: str | Path = "validation",
    params: AdamParams = PARAMS,
    experiment=None,
    sections=DEFAULT_SECTIONS,
    progress: bool = True,
    torsion_only: bool = False,
    arm=None,
    tolerance: float = TOLERANCE,
) -> list[ValidationRow]:
    """``flexarm validate``: build the rows, print the report and the verdict, write CSV and PNG.

    Args:
        out_dir: Output folder.
        params: ADAM parameters (the default arm's).
        experiment: Scenario of the experiment section (default: the full 6 s experiment).
        sections: Which sections to compute, of ``"link"``, ``"arm"``, ``"cost"`` and
            ``"experiment"`` (the last only on ADAM; a minute and 1.3 GB at 6 s).
        progress: Print the steps (stderr), the tables and the verdict (stdout).
        torsion_only: Only the variants with a twist coordinate (``--torsion``).
        arm: The arm: ``None`` (ADAM's), a :class:`~flexarm.one_arm.OneArm`, the arms of a
            pair (:func:`flexarm.control.config.arms.pair_arms`; one validation per
            distinct URDF and links) or a :class:`ValidatedArm`.
        tolerance: The verdict's bound on a model's worst frequency error [-].

    Returns:
        The rows (of every arm; with several, each case is prefixed by its arm's label).
    """
    models = tuple(v for v in MODELS if v.twists) if torsion_only else MODELS
    if "experiment" in sections and arm is not None:
        raise InvalidInputError(
            "--experiment", arm, "the ADAM pair (the section-6 experiment is ADAM's)"
        )
    arms = _arms(arm, params)
    load_before = _load()
    per_arm = len([s for s in sections if s != "experiment"])
    steps = _Steps(per_arm * len(arms) + ("experiment" in sections), progress)
    rows, text = [], []
    for v in arms:
        mine = _arm_sections(v, models, sections, steps)
        text += _report(v, mine, models, tolerance)
        if len(arms) > 1:
            mine = [r._replace(case=f"{v.label}: {r.case}") for r in mine]
        rows += mine
    if "experiment" in sections:
        what = "section-6 experiment with every model"
        exp = steps.run(what, experiment_rows, params, models, experiment)
        rows += exp
        text += format_report_sections(exp)
    write_validation(rows, out_dir)
    if progress:
        print("\n\n".join(text))
        # The cost rows are wall times: they depend on the machine and its load.
        print(f"\nmachine: before {_load_text(load_before)}; after {_load_text(_load())}")
        print(f"wrote {Path(out_dir) / 'validate.csv'}, {Path(out_dir) / 'validate.png'}")
    return rows


def _load():
    import os

    try:
        return os.getloadavg()
    except OSError:  # pragma: no cover - not on every platform
        return None


def _load_text(load) -> str:
    """The load average and core count (what the cost rows were measured under)."""
    import os

    if load is None:  # pragma: no cover
        return "load average unknown"
    one, five, fifteen = load
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} ({os.cpu_count()} cores)"
