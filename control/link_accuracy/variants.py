"""The link models ``flexarm validate`` compares, and its reference.

A :class:`LinkVariant` is a link model with its segment count (``precise``)
and twist coordinate (``torsion``); :data:`MODELS` lists the compared ones, the
last (:data:`REFERENCE`, ``precise`` with N = 20) being the reference of the
arm's modes.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["MODELS", "REFERENCE", "LinkVariant", "as_variant"]


class LinkVariant(NamedTuple):
    """A link model of the comparison: model name, ``precise`` segments, twist coordinate."""

    model: str
    segments: int = 10
    torsion: bool = False

    @property
    def label(self) -> str:
        """``precise20``, ``beam2+torsion``, ``paper``."""
        if self.model == "precise":
            return f"precise{self.segments}"
        return f"{self.model}+torsion" if self.torsion else self.model

    @property
    def twists(self) -> bool:
        """Whether the variant has a twist coordinate (``precise``, or ``torsion``)."""
        return self.model == "precise" or self.torsion


#: The link variants compared by ``flexarm validate``; the last one is the reference.
MODELS = (
    LinkVariant("paper"),
    LinkVariant("beam"),
    LinkVariant("beam", torsion=True),
    LinkVariant("beam2"),
    LinkVariant("beam2", torsion=True),
    LinkVariant("beam2c"),
    LinkVariant("beam2c", torsion=True),
    LinkVariant("precise", 5),
    LinkVariant("precise", 10),
    LinkVariant("precise", 20),
)
#: The reference of the arm's modes: ``precise`` with N = 20.
REFERENCE = LinkVariant("precise", 20)


def as_variant(v) -> LinkVariant:
    """A :class:`LinkVariant` from one, or from a ``(model, segments[, torsion])`` tuple."""
    return v if isinstance(v, LinkVariant) else LinkVariant(*v)
