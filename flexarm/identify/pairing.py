"""Measured modes paired with a model's, by character where it is given, else by order.

At each posture the measured modes (increasing frequency) are paired with the
model's locked-joint modes (:class:`~flexarm.identify.arm_model.PostureModes`):

* a measured mode with a ``character`` takes the next model mode of that
  dominant character (the second measured ``in-plane`` mode pairs with the
  model's second ``in-plane`` mode), whatever lies between;
* the others take, in frequency order, the lowest model modes not yet taken.

The pairing is made on the nominal model (strictly: every measured mode must
find its character), and made again at every evaluation of the fit by the same
rule, so that a mode that crosses another of a different character keeps its
pair; the report prints the calibrated model's pairing. A measured mode the model cannot pair (no model mode of its
character left among the modes computed) is an error, not a silent mismatch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..exceptions import InvalidInputError
from .arm_model import PostureModes
from .measured import MeasuredPosture

__all__ = ["Pairing", "pair_modes"]


class Pairing(NamedTuple):
    """Which model mode each measured mode of one posture is paired with.

    Attributes:
        model_index: Index into the model's modes, one per measured mode ``(m,)``.
        by_character: Whether each pair was made by character (else by order) ``(m,)``.
    """

    model_index: np.ndarray
    by_character: np.ndarray


def pair_modes(
    measured: MeasuredPosture, model: PostureModes, field: str, strict: bool = True
) -> Pairing:
    """Pair the measured modes of one posture with the model's (module docstring).

    Args:
        measured: The posture's measured modes.
        model: The model's modes at that posture (enough of them: the pairing
            fails rather than reach beyond).
        field: The posture's place in the file, for the error (``posture[0]``).
        strict: Refuse a measured mode whose character no free model mode has as its
            dominant one (the nominal pairing); else take the free mode with the
            largest share of that character (during a fit, where a mode of mixed
            character may tip over).

    Raises:
        InvalidInputError: a measured mode with no model mode left to pair with.
    """
    taken: set[int] = set()
    index = np.full(len(measured.modes), -1)
    by_char = np.zeros(len(measured.modes), dtype=bool)
    for i, mode in enumerate(measured.modes):
        if mode.character is None:
            continue
        free = [j for j, k in enumerate(model.kinds) if k == mode.character and j not in taken]
        if not free and not strict:
            free = [_most_of(model, mode.character, taken)]
        if not free:
            raise InvalidInputError(
                f"{field}.mode[{i}].character",
                mode.character,
                "a character the model has a mode of",
                f"the model's first {len(model.kinds)} modes have no further "
                f"{mode.character!r} mode to pair with {mode.frequency:g} Hz",
            )
        index[i], by_char[i] = free[0], True
        taken.add(free[0])
    for i, mode in enumerate(measured.modes):
        if index[i] >= 0:
            continue
        free = [j for j in range(len(model.kinds)) if j not in taken]
        if not free:
            raise InvalidInputError(
                f"{field}.mode[{i}]",
                mode.frequency,
                "a mode the model has",
                f"only {len(model.kinds)} model modes were computed",
            )
        index[i] = free[0]
        taken.add(free[0])
    return Pairing(index, by_char)


def _most_of(model: PostureModes, kind: str, taken: set[int]) -> int:
    """The free model mode with the largest strain-energy share of ``kind``."""
    from ..mode_character import CHARACTER_KINDS

    c = CHARACTER_KINDS.index(kind) if kind in CHARACTER_KINDS else None
    shares = model.character.shares.sum(axis=1)  # (n, kinds)
    best = [(shares[j, c] if c is not None else 0.0, -j) for j in range(len(model.kinds))
            if j not in taken]  # fmt: skip
    return -max(best)[1]
