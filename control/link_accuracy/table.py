"""``flexarm validate``'s printed report: one table per section, its columns as headed.

Every section is a table of models (rows) against quantities (columns), each
column one quantity in one unit and one number format:

* single links: per link, the closed forms' values, then each model's
  ``error %`` :math:`= 100\\,(value/reference - 1)` per quantity;
* the arm: per posture, the reference's frequencies [Hz], then each model's
  ``f<k> error %`` and its least ``overlap`` [-];
* cost: ``nv`` and the forward-dynamics time [us];
* the experiment (``--experiment``): the largest peak-deflection error, the
  ``F_rx`` error [%] and the cost per step [us].

A cell the model does not have (a tip twist without a twist coordinate) shows
``-``. The full rows are in ``validate.csv``.
"""

from __future__ import annotations

import math
import re

__all__ = ["NOT_APPLICABLE", "format_report_sections", "format_table", "read_table"]

#: What a cell without a value shows.
NOT_APPLICABLE = "-"
_MODEL_WIDTH = 15
_WIDTH = 12
_LINK_COLUMNS = {
    "frequency": "f1 error %",
    "tip_deflection": "tip defl. error %",
    "sag": "sag error %",
    "tip_twist": "twist error %",
    "torsion_frequency": "f_twist error %",
}


def _num(value: float, fmt: str, width: int) -> str:
    return f"{NOT_APPLICABLE:>{width}s}" if not math.isfinite(value) else f"{value:{width}{fmt}}"


def _matrix(models, columns, cell) -> list[str]:
    """Rows of ``models`` under ``columns`` ``((heading, fmt), ...)``; ``cell(model, i)``."""
    widths = [max(_WIDTH, len(h)) for h, _ in columns]
    head = f"  {'model':{_MODEL_WIDTH}s}" + "".join(
        f"  {h:>{w}s}" for (h, _), w in zip(columns, widths, strict=True)
    )
    lines = [head]
    for m in models:
        cells = [
            _num(cell(m, i), fmt, w)
            for i, ((_, fmt), w) in enumerate(zip(columns, widths, strict=True))
        ]
        lines.append(f"  {m:{_MODEL_WIDTH}s}" + "".join(f"  {c}" for c in cells))
    return lines


def _lookup(rows):
    index = {(r.case, r.quantity, r.model): r for r in rows}

    def get(case, quantity, model, attr):
        r = index.get((case, quantity, model))
        return math.nan if r is None else getattr(r, attr)

    return get


def _link_section(rows) -> list[str]:
    get = _lookup(rows)
    lines = ["single clamped links against the Euler-Bernoulli closed forms"]
    quantities = list(_LINK_COLUMNS)
    for case in dict.fromkeys(r.case for r in rows):
        mine = [r for r in rows if r.case == case]
        models = list(dict.fromkeys(r.model for r in mine))
        ref = {q: get(case, q, models[0], "reference") for q in quantities}
        f_twist = ref["torsion_frequency"]
        f_twist = f"{f_twist:.3f} Hz" if math.isfinite(f_twist) else "- (no rod diameter)"
        lines.append(
            f"{case}: closed forms f1 {ref['frequency']:.3f} Hz, tip deflection "
            f"{1e3 * ref['tip_deflection']:.4f} mm under 10 N, sag {1e3 * ref['sag']:.4f} mm, "
            f"tip twist {1e3 * ref['tip_twist']:.4f} mrad under 1 N m, f_twist {f_twist}"
        )
        columns = [(_LINK_COLUMNS[q], ".3f") for q in quantities]
        lines += _matrix(
            models, columns, lambda m, i, case=case: 100 * get(case, quantities[i], m, "error")
        )
    return lines


def _arm_section(rows, label: str) -> list[str]:
    get = _lookup(rows)
    freq = [r for r in rows if r.quantity[1:].isdigit()]
    count = max(int(r.quantity[1:]) for r in freq)
    names = [f"f{k}" for k in range(1, count + 1)]
    ref_label = next(r.model for r in freq if r.error == 0.0)
    lines = [f"{label}, joints locked: modes paired by character with {ref_label}'s"]
    for case in dict.fromkeys(r.case for r in freq):
        models = list(dict.fromkeys(r.model for r in freq if r.case == case))
        f_ref = ", ".join(f"{get(case, n, models[0], 'reference'):.3f}" for n in names)
        lines.append(f"{case}: {ref_label} {f_ref} Hz")
        columns = [(f"{n} error %", ".3f") for n in names] + [("least overlap", ".3f")]

        def cell(m, i, case=case):
            if i < count:
                return 100 * get(case, names[i], m, "error")
            return min(get(case, f"{n} overlap", m, "value") for n in names)

        lines += _matrix(models, columns, cell)
    return lines


def _cost_section(rows) -> list[str]:
    get = _lookup(rows)
    case = rows[0].case
    models = list(dict.fromkeys(r.model for r in rows))
    columns = [("nv", ".0f"), ("fwd dyn. [us]", ".2f")]

    def cell(m, i):
        return (
            get(case, "nv", m, "value")
            if i == 0
            else 1e6 * get(case, "forward dynamics", m, "value")
        )

    return [
        "cost of each model on the arm (one forward-dynamics evaluation, best of 5)",
        *_matrix(models, columns, cell),
    ]


def _experiment_section(rows) -> list[str]:
    models = list(dict.fromkeys(r.model for r in rows))
    columns = [("peak defl. max error %", ".3f"), ("F_rx error %", ".3f"), ("step [us]", ".1f")]

    def cell(m, i):
        mine = [r for r in rows if r.model == m]
        if i == 0:
            return 100 * max(abs(r.error) for r in mine if r.quantity.startswith("peak"))
        if i == 1:
            return 100 * next(r.error for r in mine if r.quantity == "F_rx last 1 s")
        return 1e6 * next(r.value for r in mine if r.quantity == "cost per step")

    return [
        "section-6 experiment (paper law) against the finest precise model",
        *_matrix(models, columns, cell),
    ]


def format_report_sections(rows, label: str = "the arm") -> list[str]:
    """The printed tables of ``rows``, one string per section present (module docstring)."""
    out = []
    for section, fmt in (
        ("link", _link_section),
        ("arm", lambda r: _arm_section(r, label)),
        ("cost", _cost_section),
        ("experiment", _experiment_section),
    ):
        mine = [r for r in rows if r.section == section]
        if mine:
            out.append("\n".join(fmt(mine)))
    return out


def format_table(rows) -> str:
    """Every row as fixed-width text: value, reference, and the error in % (``-``: none)."""
    lines = [
        f"{'section':10s} {'case':10s} {'quantity':26s} {'model':13s} {'value':>13s} "
        f"{'reference':>13s} {'error %':>9s}"
    ]
    for r in rows:
        lines.append(
            f"{r.section:10s} {r.case:10s} {r.quantity:26s} {r.model:13s} "
            f"{_num(r.value, '.6g', 13)} {_num(r.reference, '.6g', 13)} "
            f"{_num(100 * r.error, '.3f', 9)}"
        )
    return "\n".join(lines)


def read_table(text: str) -> dict[str, dict[str, float]]:
    """A :func:`_matrix` table back as ``{model: {heading: value}}`` (``NaN`` for ``-``).

    ``text`` starts at the heading line (``  model  ...``); for tests and scripts.
    """
    lines = text.splitlines()
    head = lines[0]
    headings, ends = [], []
    pos = _MODEL_WIDTH + 2
    for part in re.split(r"\s{2,}", head[pos:].strip()):
        end = head.index(part, pos) + len(part)
        headings.append(part)
        ends.append(end)
        pos = end
    out = {}
    for line in lines[1:]:
        if not line.startswith("  ") or not line.strip():
            break
        model = line[2 : 2 + _MODEL_WIDTH].strip()
        starts = [_MODEL_WIDTH + 2, *ends[:-1]]
        cells = [line[a:b].strip() for a, b in zip(starts, ends, strict=True)]
        out[model] = {
            h: (math.nan if c == NOT_APPLICABLE else float(c))
            for h, c in zip(headings, cells, strict=True)
        }
    return out
