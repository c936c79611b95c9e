"""Sweep grids: which parameters a sweep varies, their values, and the points.

A grid is a list of axes, each a parameter name with one or more values; its
points are the Cartesian product of the axes (the last axis varies fastest).
The names are the scalar fields of :class:`~flexarm.control.Experiment`
(``K_zp``, ``K_hp``, ``K_i``, ``control_period``, ``internal_force``, …) plus
two model parameters of the ADAM pair, ``object_mass`` [kg] and
``stiffness_scale`` [-] (a factor on the bending and torsional stiffness
``EI``, ``GJ`` of both flexible links of both arms).

On the command line an axis is ``NAME=v1,v2,...`` or the range form
``NAME=start:stop:count`` (``count`` values from ``start`` to ``stop``
inclusive, :func:`numpy.linspace`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flexarm.control.scenario.run import Experiment
from flexarm.exceptions import InvalidInputError

__all__ = [
    "EXPERIMENT_NAMES",
    "GRID_NAMES",
    "MAX_GRID_POINTS",
    "MODEL_NAMES",
    "GridAxis",
    "SweepGrid",
    "check_grid_value",
    "parse_axis",
]

#: Scalar fields of :class:`Experiment` a grid may vary (``selection`` is not a scalar).
EXPERIMENT_NAMES = tuple(
    f.name for f in dataclasses.fields(Experiment) if isinstance(f.default, float)
)
#: Model parameters a grid may vary: the object's mass [kg] and a factor on the links' stiffness.
MODEL_NAMES = ("object_mass", "stiffness_scale")
#: Every name a grid axis may have.
GRID_NAMES = EXPERIMENT_NAMES + MODEL_NAMES

#: Most points of one sweep: each point is a full run (about 0.1 s of CPU for the
#: 6 s paper run on the compiled kernel, 1 s on the Python path), so 1e5 points
#: are hours to a day on two cores; a larger map is better split into several
#: sweeps (each with its own resumable journal). Checked before any value list
#: or point is made (a ``start:stop:1e9`` range asked NumPy for 7.45 GiB).
MAX_GRID_POINTS = 100_000

# Names whose values must be > 0 (all others must be >= 0).
_POSITIVE = {
    "control_period",
    "physics_step",
    "duration",
    "motion_duration",
    "object_mass",
    "stiffness_scale",
}
# Names that may be negative (a signed force/moment target or travel).
_SIGNED = {"internal_force", "internal_moment", "motion_distance"}


def check_grid_value(name: str, value) -> float:
    """``value`` as a float if it is a valid value of grid name ``name``, else raise."""
    if isinstance(value, bool):
        raise InvalidInputError(name, value, "a real number")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, value, "a real number") from exc
    if not math.isfinite(x):
        raise InvalidInputError(name, value, "a finite number")
    if name in _POSITIVE and x <= 0.0:
        raise InvalidInputError(name, value, "a number > 0")
    if name not in _POSITIVE and name not in _SIGNED and x < 0.0:
        raise InvalidInputError(name, value, "a number >= 0")
    return x


@dataclass(frozen=True)
class GridAxis:
    """One axis of a sweep grid.

    Attributes:
        name: A name of :data:`GRID_NAMES`.
        values: Its values, in the units of that field (SI), at least one, no repeats.
    """

    name: str
    values: tuple[float, ...]

    def __post_init__(self):
        if self.name not in GRID_NAMES:
            raise InvalidInputError("grid", self.name, f"a name among {', '.join(GRID_NAMES)}")
        if isinstance(self.values, str | bytes) or not isinstance(self.values, Iterable):
            raise InvalidInputError(self.name, self.values, "a sequence of numbers")
        if hasattr(self.values, "__len__") and len(self.values) > MAX_GRID_POINTS:
            raise InvalidInputError(
                self.name, f"{len(self.values)} values", f"at most {MAX_GRID_POINTS} values"
            )
        values = tuple(check_grid_value(self.name, v) for v in self.values)
        if not values:
            raise InvalidInputError(self.name, self.values, "at least one value")
        if len(set(values)) != len(values):
            raise InvalidInputError(self.name, values, "distinct values")
        object.__setattr__(self, "values", values)


@dataclass(frozen=True)
class SweepGrid:
    """The axes of a sweep; its points are their Cartesian product.

    Attributes:
        axes: The axes, distinct names, in the order given (last varies fastest).
    """

    axes: tuple[GridAxis, ...]

    def __post_init__(self):
        axes = tuple(self.axes)
        if not axes:
            raise InvalidInputError("grid", axes, "at least one axis NAME=v1,v2,...")
        names = [a.name for a in axes]
        if len(set(names)) != len(names):
            raise InvalidInputError("grid", names, "each name at most once")
        n_points = math.prod(len(a.values) for a in axes)
        if n_points > MAX_GRID_POINTS:
            shape = " x ".join(str(len(a.values)) for a in axes)
            raise InvalidInputError(
                "grid",
                f"{shape} = {n_points} points",
                f"at most {MAX_GRID_POINTS} points (MAX_GRID_POINTS; split the sweep)",
            )
        object.__setattr__(self, "axes", axes)

    @classmethod
    def from_mapping(cls, grid: Mapping[str, Sequence[float]]) -> SweepGrid:
        """A grid from ``{name: values}`` (insertion order)."""
        if isinstance(grid, SweepGrid):
            return grid
        if not isinstance(grid, Mapping):
            raise InvalidInputError("grid", grid, "a mapping {name: values} or a SweepGrid")
        return cls(tuple(GridAxis(str(k), v) for k, v in grid.items()))

    @classmethod
    def from_args(cls, args: Sequence[str]) -> SweepGrid:
        """A grid from command-line axes ``NAME=v1,v2,...`` or ``NAME=start:stop:count``."""
        return cls(tuple(parse_axis(a) for a in args))

    @property
    def names(self) -> tuple[str, ...]:
        """The axis names."""
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values per axis."""
        return tuple(len(a.values) for a in self.axes)

    def points(self) -> list[dict[str, float]]:
        """Every point as ``{name: value}``, the last axis varying fastest."""
        return [
            dict(zip(self.names, combo, strict=True))
            for combo in itertools.product(*(a.values for a in self.axes))
        ]


def parse_axis(text: str) -> GridAxis:
    """Parse ``NAME=v1,v2,...`` or ``NAME=start:stop:count`` into a :class:`GridAxis`.

    Raises:
        InvalidInputError: Naming the ``grid`` field and the text for a missing
            ``=``, an unknown name, an empty list, a non-number, or a range whose
            count is not an integer >= 1.
    """
    if not isinstance(text, str) or "=" not in text:
        raise InvalidInputError("grid", text, "NAME=v1,v2,... or NAME=start:stop:count")
    name, _, rhs = text.partition("=")
    name, rhs = name.strip(), rhs.strip()
    if name not in GRID_NAMES:
        raise InvalidInputError("grid", name, f"a name among {', '.join(GRID_NAMES)}")
    if not rhs:
        raise InvalidInputError("grid", text, f"at least one value after '{name}='")
    if ":" in rhs:
        parts = [p.strip() for p in rhs.split(":")]
        if len(parts) != 3:
            raise InvalidInputError("grid", text, f"{name}=start:stop:count")
        try:
            start, stop = float(parts[0]), float(parts[1])
            count = int(parts[2])
        except ValueError as exc:
            raise InvalidInputError(
                "grid", text, f"{name}=start:stop:count with numbers and an integer count"
            ) from exc
        if count < 1:
            raise InvalidInputError("grid", text, "a range count >= 1")
        if count > MAX_GRID_POINTS:
            raise InvalidInputError(
                "grid", text, f"a range count <= {MAX_GRID_POINTS} (MAX_GRID_POINTS)"
            )
        if not (math.isfinite(start) and math.isfinite(stop)):
            raise InvalidInputError("grid", text, f"{name}=start:stop:count with finite numbers")
        values = np.linspace(start, stop, count).tolist() if count > 1 else [start]
        return GridAxis(name, tuple(values))
    values = []
    for item in rhs.split(","):
        item = item.strip()
        try:
            values.append(float(item))
        except ValueError as exc:
            raise InvalidInputError(
                "grid", text, f"comma-separated numbers after '{name}='", f"bad item {item!r}"
            ) from exc
    return GridAxis(name, tuple(values))
