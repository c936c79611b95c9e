"""The cooperative systems a sweep runs on, built once per distinct model per process.

A model is named by a :class:`ModelKey`: the link model variant (and the
segment count of the ``"precise"`` one), the object's mass and a factor on the
flexible links' stiffness. :func:`adam_params_for`
derives the ADAM parameter set with :func:`dataclasses.replace` (the defaults
of :mod:`flexarm.adam.params` are never changed) and :func:`cached_system`
keeps one :class:`~flexarm.cooperative.CooperativeSystem` per key in each
process, so a Dask worker builds a model once, not once per point.

**Stiffness scale.** ``stiffness_scale`` multiplies ``EI`` and ``GJ`` of links
3 and 5 (both arms), i.e. the Young's and shear moduli of the rods together:
every spring of the lumped model, :math:`k = 3EI/l^3` [N/m], scales by it. The
structural damping keeps its damping ratio (flexarm derives the damping from
the stiffness, mass and ``damping_ratio``), so it scales by its square root.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from flexarm.adam.params import PARAMS, AdamParams
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive
from flexarm.spec import LINK_MODELS, TORSION_MODELS

__all__ = [
    "MODEL_VARIANTS",
    "ModelKey",
    "adam_params_for",
    "build_system",
    "cached_system",
    "clear_system_cache",
]

#: Link model variants a sweep accepts (those of ``adam_system(model=...)``).
MODEL_VARIANTS = LINK_MODELS
_DEFAULT_SEGMENTS = 10

_STIFFNESS_FIELDS = ("link3_EI", "link3_GJ", "link5_EI", "link5_GJ")


@dataclass(frozen=True)
class ModelKey:
    """What distinguishes one cooperative system of a sweep from another.

    Attributes:
        model: Link model variant (one of :data:`MODEL_VARIANTS`).
        object_mass: Mass of the held object [kg].
        stiffness_scale: Factor on ``EI`` and ``GJ`` of the flexible links [-].
        segments: Rigid segments per link of the ``"precise"`` model (set to the
            default 10 for the other variants, which do not use it).
        torsion: Twist coordinates of ``"beam"`` / ``"beam2"`` links (``--torsion``).
    """

    model: str = "paper"
    object_mass: float = PARAMS.value("object_mass")
    stiffness_scale: float = 1.0
    segments: int = _DEFAULT_SEGMENTS
    torsion: bool = False

    def __post_init__(self):
        if self.model not in MODEL_VARIANTS:
            raise InvalidInputError("model", self.model, f"one of {MODEL_VARIANTS}")
        seg = self.segments
        if isinstance(seg, bool) or not isinstance(seg, int) or seg < 1:
            raise InvalidInputError("segments", seg, "an integer >= 1")
        if self.model != "precise":
            object.__setattr__(self, "segments", _DEFAULT_SEGMENTS)
        if not isinstance(self.torsion, bool) or (
            self.torsion and self.model not in (*TORSION_MODELS, "precise")
        ):
            raise InvalidInputError(
                "torsion", self.torsion, f"true only with a model among {TORSION_MODELS}"
            )
        if self.model == "precise":  # always twists
            object.__setattr__(self, "torsion", False)
        object.__setattr__(self, "object_mass", check_positive("object_mass", self.object_mass))
        object.__setattr__(
            self, "stiffness_scale", check_positive("stiffness_scale", self.stiffness_scale)
        )


def adam_params_for(key: ModelKey, params: AdamParams = PARAMS) -> AdamParams:
    """``params`` with the object mass and scaled link stiffness of ``key``.

    Unchanged values stay the very same :class:`~flexarm.adam.params.Param`
    objects, so ``ModelKey()`` gives back ``params`` field for field.
    """
    changes = {}
    if key.object_mass != params.value("object_mass"):
        p = params.object_mass
        changes["object_mass"] = dataclasses.replace(
            p, value=key.object_mass, source=f"sweep value (default: {p.value} kg, {p.source})"
        )
    if key.stiffness_scale != 1.0:
        for name in _STIFFNESS_FIELDS:
            p = getattr(params, name)
            changes[name] = dataclasses.replace(
                p,
                value=p.value * key.stiffness_scale,
                source=f"{p.source} x {key.stiffness_scale!r} (sweep stiffness scale)",
            )
    return dataclasses.replace(params, **changes) if changes else params


def build_system(key: ModelKey) -> CooperativeSystem:
    """A new ADAM pair for ``key`` (no cache)."""
    from flexarm.adam.system import adam_system

    return adam_system(
        adam_params_for(key), model=key.model, segments=key.segments, torsion=key.torsion
    )


_CACHE: dict[ModelKey, CooperativeSystem] = {}


def cached_system(key: ModelKey) -> CooperativeSystem:
    """The ADAM pair for ``key``, built on the first call in this process."""
    system = _CACHE.get(key)
    if system is None:
        system = _CACHE[key] = build_system(key)
    return system


def clear_system_cache() -> None:
    """Forget every cached system of this process."""
    _CACHE.clear()
