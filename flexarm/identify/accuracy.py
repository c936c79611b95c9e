"""What each link model can represent: its frequency error per mode character and order.

A lumped link model fitted to a mode it cannot represent drags the parameters
away: ``beam2`` puts a straight arm's second bending pair 8.5 % below the
continuous beam by construction, so a fit of ``beam2`` to a measured second
pair moves ``EI`` by about 17 %. :data:`MODEL_ACCURACY` holds, per link model,
the largest relative frequency error of its locked-joint modes of each kind
(``in-plane``, ``out-of-plane``, ``twist``) and order (1: the first mode of
that kind) against ``precise`` with 20 segments, over the ADAM arm at three
postures (straight, the section-6 posture, and joints 2/4/6 at
0.3/-1.2/0.8 rad), rounded up; ``inf`` where the model has no such mode
(no twist coordinate, or too few coordinates). ``precise`` is held as
:math:`c/N^2` for ``N`` segments (the error of a segmented beam falls as the
square of the segment length), fitted to its 5- and 10-segment errors.
tests/test_identify_accuracy.py recomputes the errors and checks that the table
bounds them.

:func:`mode_accuracy` is what ``flexarm identify`` uses: with the measurement
noise :math:`\\sigma` each frequency residual is weighted by
:math:`1/\\sqrt{\\sigma^2 + a^2}` (:math:`a` the model's accuracy for the
paired mode), and a mode beyond :data:`DROP_ACCURACY` is dropped with a warning
(the model cannot represent it; a finer model can).
"""

from __future__ import annotations

import math

from ..exceptions import InvalidInputError

__all__ = ["DROP_ACCURACY", "MODEL_ACCURACY", "PRECISE_ACCURACY", "mode_accuracy"]

#: A paired mode whose model error exceeds this is dropped from the fit [-].
DROP_ACCURACY = 0.05

_INF = math.inf
#: Largest relative frequency error per (kind, order), orders 1-4 [-].
MODEL_ACCURACY = {
    "paper": {"in-plane": (0.67, 0.40, _INF, _INF), "out-of-plane": (0.67, 0.68, _INF, _INF),
              "twist": (_INF,) * 4},
    "beam": {"in-plane": (0.083, 0.13, _INF, _INF), "out-of-plane": (0.60, 0.67, _INF, _INF),
             "twist": (_INF,) * 4},
    "beam+torsion": {"in-plane": (0.083, 0.13, _INF, _INF),
                     "out-of-plane": (0.056, 0.23, _INF, _INF), "twist": (0.15, 0.12, _INF, _INF)},
    "beam2": {"in-plane": (0.003, 0.086, 0.036, 0.37), "out-of-plane": (0.60, 0.67, 0.50, 0.35),
              "twist": (_INF,) * 4},
    "beam2+torsion": {"in-plane": (0.003, 0.086, 0.036, 0.37),
                      "out-of-plane": (0.012, 0.13, 0.55, 0.35), "twist": (0.074, _INF, _INF, _INF)},
    "beam2c": {"in-plane": (0.001, 0.041, 0.105, 0.27), "out-of-plane": (0.60, 0.66, 0.49, 0.26),
               "twist": (_INF,) * 4},
    "beam2c+torsion": {"in-plane": (0.001, 0.041, 0.105, 0.27),
                       "out-of-plane": (0.010, 0.041, 0.51, 0.31),
                       "twist": (0.002, _INF, _INF, _INF)},
}  # fmt: skip
#: ``precise``: :math:`c` of the error :math:`c/N^2` per (kind, order) [-].
PRECISE_ACCURACY = {
    "in-plane": (0.043, 0.24, 0.24, 0.13),
    "out-of-plane": (0.12, 0.12, 0.41, 0.35),
    "twist": (0.05, 0.06, _INF, _INF),
}


def mode_accuracy(model: str, segments: int, torsion: bool, kind: str, order: int) -> float:
    """The relative frequency error of ``model`` on the ``order``-th mode of ``kind`` [-].

    Args:
        model: The link model (:data:`flexarm.spec.LINK_MODELS`).
        segments: Segments per link (``precise``).
        torsion: Whether the lumped model has its twist coordinate.
        kind: ``in-plane``, ``out-of-plane`` or ``twist`` (``joint``: exact, 0).
        order: 1 for the first mode of that kind.

    Returns:
        The bound, or ``inf`` beyond what the table covers.
    """
    if kind == "joint":
        return 0.0
    if model == "precise":
        table = PRECISE_ACCURACY
        c = table.get(kind, (_INF,))[order - 1] if 1 <= order <= 4 else _INF
        return c / segments**2 if math.isfinite(c) else _INF
    key = f"{model}+torsion" if torsion and f"{model}+torsion" in MODEL_ACCURACY else model
    if key not in MODEL_ACCURACY:
        raise InvalidInputError("model", model, f"one of {', '.join(MODEL_ACCURACY)} or precise")
    row = MODEL_ACCURACY[key].get(kind)
    return row[order - 1] if row is not None and 1 <= order <= 4 else _INF
