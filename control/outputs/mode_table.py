"""A modal table as text (``flexarm modes``): one number format per column.

Each mode of a :class:`~flexarm.modes.ModalTable` is one row, by kind:

* **oscillatory** (a complex pair :math:`s = -\\zeta\\omega \\pm i\\omega\\sqrt{1-\\zeta^2}`):
  its natural frequency :math:`f = |s|/2\\pi` [Hz] and damping ratio
  :math:`\\zeta` [-];
* **real** (an overdamped, non-oscillating mode, :math:`s` real): no frequency
  and no damping ratio but its **decay rate** :math:`\\sigma = -s` [1/s] (the
  mode decays as :math:`e^{-\\sigma t}`; negative: it grows), in the decay-rate
  column, which oscillatory modes fill with :math:`\\zeta\\omega = -\\mathrm{Re}\\,s` too;
* **rigid** (:math:`s = 0`, a motion nothing restores): decay rate 0 and no
  strain-energy shares (a rigid motion strains nothing the mode could be told by).

Discrete tables (the sampled loop) add :math:`|z|`. The last column is each
mode's character, its strain-energy shares (:class:`~flexarm.modes.ModeCharacter`).
A column that does not apply to a row shows ``-``.
"""

from __future__ import annotations

import numpy as np

from flexarm.mode_character import CHARACTER_KINDS

__all__ = ["COLUMNS", "column_values", "format_modal_table", "mode_row"]

#: The table's columns: heading, width, number format (``None``: text).
COLUMNS = (
    ("mode", 4, "d"),
    ("kind", 11, None),
    ("f [Hz]", 10, ".4f"),
    ("zeta [-]", 9, ".5f"),
    ("decay rate [1/s]", 16, ".4f"),
)
#: The discrete tables' extra column.
ABS_Z = ("|z| [-]", 9, ".6f")
#: What a cell that does not apply shows.
NOT_APPLICABLE = "-"


def _cell(value, width: int, fmt: str | None) -> str:
    if value is None:
        return f"{NOT_APPLICABLE:>{width}s}"
    if fmt is None:
        return f"{value:{width}s}"
    return f"{value:{width}{fmt}}"


def mode_row(table, i: int) -> dict:
    """The values of mode ``i``'s cells by heading (``None``: not applicable)."""
    kind = table.kinds[i]
    s = complex(table.eigenvalues[i])
    oscillatory = kind == "oscillatory"
    row = {
        "mode": i + 1,
        "kind": kind,
        "f [Hz]": float(table.frequencies[i]) if oscillatory else None,
        "zeta [-]": float(table.damping_ratios[i]) if oscillatory else None,
        "decay rate [1/s]": 0.0 if kind == "rigid" else float(-s.real),
    }
    if table.magnitudes is not None:
        row[ABS_Z[0]] = float(table.magnitudes[i])
    return row


def format_modal_table(table, character=None, indent: str = "  ") -> str:
    """The rows of ``table`` under their headings (module docstring).

    Args:
        table: A :class:`~flexarm.modes.ModalTable`.
        character: Its :class:`~flexarm.modes.ModeCharacter` (``None``: no shares column).
        indent: Prefix of every line.
    """
    columns = COLUMNS + ((ABS_Z,) if table.magnitudes is not None else ())
    head = "  ".join(f"{h:>{w}s}" if f else f"{h:{w}s}" for h, w, f in columns)
    if character is not None:
        head += "  strain energy (" + ", ".join(_kind_names()) + ")"
    lines = [indent + head.rstrip()]
    for i in range(len(table.frequencies)):
        row = mode_row(table, i)
        line = "  ".join(_cell(row[h], w, f) for h, w, f in columns)
        if character is not None:
            shares = "-" if table.kinds[i] == "rigid" else character.label(i)
            line += "  " + shares
        lines.append(indent + line)
    return "\n".join(lines)


def _kind_names() -> list[str]:
    """``in-plane, out-of-plane bending, twist`` (and any further kinds of the character)."""
    names = list(CHARACTER_KINDS)
    if names[:2] == ["in-plane", "out-of-plane"]:
        names[1] = "out-of-plane bending"
    return names


def column_values(text: str, heading: str) -> list[float]:
    """The numbers of column ``heading`` of a table printed by :func:`format_modal_table`.

    ``NaN`` where the cell is ``-``; for tests and scripts that read the printed table.
    """
    lines = text.splitlines()
    head = lines[0]
    end = head.index(heading) + len(heading)
    columns = (*COLUMNS, ABS_Z)
    (width,) = [w for h, w, _ in columns if h == heading]
    start = end - max(width, len(heading))
    out = []
    for line in lines[1:]:
        cell = line[start:end].strip()
        out.append(np.nan if cell == NOT_APPLICABLE else float(cell))
    return out
