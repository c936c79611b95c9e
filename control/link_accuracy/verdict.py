"""The verdict of ``flexarm validate``: which link model to use for this arm, and what it costs.

From the arm's rows (:func:`~flexarm.control.link_accuracy.rows.arm_rows`: the
first modes of the reference ``precise`` N = 20 at each posture, each paired by
character with a mode of every model) and the cost rows (``nv``, the
forward-dynamics time), each model gets a :class:`ModelVerdict`:

* its **worst frequency error** :math:`\\max |f/f_{ref} - 1|` over the postures and
  the reference's first modes, and where it is;
* its **least overlap** with the reference's characters (1: the same split of
  the strain energy over links, in-plane, out-of-plane bending and twist);
* **within**: the worst error at most ``tolerance`` (2 % by default) and every
  paired mode of the reference's character (overlap at least :data:`SAME_CHARACTER`),
  i.e. the model has the arm's first modes, not only modes near their frequencies.

The model **to use** is the smallest one within (fewest coordinates ``nv``, the
cost of every step; on a tie the one listed first); when none is, the reference
itself.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["SAME_CHARACTER", "TOLERANCE", "ModelVerdict", "format_verdicts", "verdicts"]

#: Default bound on a model's worst frequency error against the reference [-].
TOLERANCE = 0.02
#: Least overlap of a paired mode with the reference's character to count as the same [-].
SAME_CHARACTER = 0.9


class ModelVerdict(NamedTuple):
    """One model's verdict (module docstring).

    Attributes:
        model: The model's label (``beam2+torsion``).
        nv: Coordinates of the arm in this model.
        forward_dynamics: Time of one forward-dynamics evaluation [s] (NaN: not measured).
        worst_error: :math:`\\max |f/f_{ref} - 1|` [-] (0 for the reference).
        worst_at: Where (``"posture f3"``).
        least_overlap: The smallest overlap of a paired mode [-].
        within: Within the tolerance and of the same character.
        use: The model to use for this arm.
        reference: The reference itself.
    """

    model: str
    nv: float
    forward_dynamics: float
    worst_error: float
    worst_at: str
    least_overlap: float
    within: bool
    use: bool
    reference: bool


def _cost(rows, model: str, quantity: str) -> float:
    return next(
        (
            r.value
            for r in rows
            if r.section == "cost" and r.model == model and r.quantity == quantity
        ),
        math.nan,
    )


def verdicts(
    rows, tolerance: float = TOLERANCE, reference: str = "precise20"
) -> list[ModelVerdict]:
    """A :class:`ModelVerdict` per model of the arm rows (empty without arm rows).

    Args:
        rows: The validation rows (their ``arm`` and ``cost`` sections are read).
        tolerance: Bound on the worst frequency error [-].
        reference: The reference's label.
    """
    freq = [r for r in rows if r.section == "arm" and r.quantity[1:].isdigit()]
    overlaps = {
        (r.case, r.quantity.split()[0], r.model): r.value
        for r in rows
        if r.section == "arm" and r.quantity.endswith(" overlap")
    }
    out = []
    for model in dict.fromkeys(r.model for r in freq):
        mine = [r for r in freq if r.model == model]
        worst = max(mine, key=lambda r: abs(r.error))
        least = min(overlaps[(r.case, r.quantity, model)] for r in mine)
        is_ref = model == reference
        within = is_ref or (abs(worst.error) <= tolerance and least >= SAME_CHARACTER)
        out.append(
            ModelVerdict(
                model,
                _cost(rows, model, "nv"),
                _cost(rows, model, "forward dynamics"),
                abs(worst.error),
                f"{worst.case} {worst.quantity}",
                least,
                within,
                False,
                is_ref,
            )
        )
    candidates = [v for v in out if v.within and not v.reference] or [v for v in out if v.reference]
    if candidates:
        chosen = min(candidates, key=lambda v: v.nv if math.isfinite(v.nv) else math.inf)
        out = [v._replace(use=v is chosen) for v in out]
    return out


def _status(v: ModelVerdict, tolerance: float) -> str:
    if v.reference:
        return "reference"
    if v.within:
        return f"within {100 * tolerance:g} %"
    if v.worst_error > tolerance:
        return f"off by more than {100 * tolerance:g} %"
    return "within on frequency, but a mode of another character"


def format_verdicts(found: list[ModelVerdict], label: str, tolerance: float = TOLERANCE) -> str:
    """The verdict table and its conclusion: which model to use for ``label``, at what cost."""
    head = (
        f"  {'model':15s}  {'nv':>5s}  {'worst |f error| %':>17s}  {'least overlap':>13s}  "
        f"{'at':18s}  verdict"
    )
    lines = [head]
    for v in found:
        err = "-" if v.reference else f"{100 * v.worst_error:.3f}"
        at = "-" if v.reference else v.worst_at
        mark = "  <- use" if v.use else ""
        lines.append(
            f"  {v.model:15s}  {v.nv:5.0f}  {err:>17s}  {v.least_overlap:13.3f}  {at:18s}  "
            f"{_status(v, tolerance)}{mark}"
        )
    (chosen,) = [v for v in found if v.use]
    ref = next((v for v in found if v.reference), chosen)
    if chosen.reference:
        why = f"no other model is within {100 * tolerance:g} % with the same characters"
    else:
        why = (
            f"the smallest model within {100 * tolerance:g} % of {ref.model} on these modes, "
            f"worst {100 * chosen.worst_error:.2f} % ({chosen.worst_at})"
        )
    cost = f"nv {chosen.nv:.0f}"
    if not chosen.reference:
        cost += f" against {ref.nv:.0f} for {ref.model}"
    if math.isfinite(chosen.forward_dynamics) and math.isfinite(ref.forward_dynamics):
        cost += f"; forward dynamics {1e6 * chosen.forward_dynamics:.1f} us" + (
            "" if chosen.reference else f" against {1e6 * ref.forward_dynamics:.1f} us"
        )
    lines.append(f"use {chosen.model} for {label}: {why}; cost {cost}")
    return "\n".join(lines)
