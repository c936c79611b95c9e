"""A sweep over the keys of a pair configuration (``flexarm sweep CONFIG.toml --grid KEY=...``).

Each point's configuration is the file's with the grid's values replaced
(:func:`~flexarm.control.sweep.config_keys.with_values`) and re-validated by the
parser that reads the file (:func:`~flexarm.control.config.loader.parse_config`),
all before anything runs. A :class:`ConfigPoint` carries that data; on a worker
it is parsed again, its pair built once per distinct model
(:func:`cached_pair`: the arms, the object, gravity, joint dynamics and the servos'
armature; gains, law and task do not rebuild it) and run as ``flexarm run`` runs
the file (its controller, ``[qp]`` options and grasp), on the same runner, with
the same metrics and both verdicts: the run's and the spectral radius of the
sampled loop with the hybrid law of the point's ``[task]`` and servos (NaN for a
law of the user's own or a compliant grasp, whose loops the linear model does not
describe).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from flexarm.control.config.loader import parse_config
from flexarm.control.sweep.config_keys import (
    check_key,
    configuration_keys,
    inline_specs,
    with_values,
)
from flexarm.control.sweep.grid import SweepGrid, split_axis
from flexarm.control.sweep.metrics import PointMetrics, StabilityBounds, point_metrics
from flexarm.control.sweep.runner import PointResult, bounded_metrics
from flexarm.exceptions import InvalidInputError
from flexarm.input_files import field_error
from flexarm.toml_file import read_toml

__all__ = [
    "ConfigAxis",
    "ConfigPoint",
    "cached_pair",
    "config_grid",
    "make_config_points",
    "run_config_point",
]


@dataclass(frozen=True)
class ConfigAxis:
    """One axis over a configuration key: its name as given and its values (finite, distinct)."""

    name: str
    values: tuple[float, ...]

    def __post_init__(self):
        values = tuple(self.values)
        if not values:
            raise InvalidInputError(self.name, values, "at least one value")
        if not all(math.isfinite(v) for v in values):
            raise InvalidInputError(self.name, values, "finite numbers")
        if len(set(values)) != len(values):
            raise InvalidInputError(self.name, values, "distinct values")
        object.__setattr__(self, "values", tuple(float(v) for v in values))


def config_grid(grid) -> SweepGrid:
    """A grid of :class:`ConfigAxis` from ``["KEY=v1,v2", ...]`` or ``{KEY: values}``."""
    if isinstance(grid, SweepGrid):
        return grid
    if isinstance(grid, Mapping):
        axes = [ConfigAxis(str(k), tuple(float(x) for x in v)) for k, v in grid.items()]
    elif isinstance(grid, list | tuple):
        axes = [ConfigAxis(*split_axis(a)) for a in grid]
    else:
        raise InvalidInputError("grid", grid, "a mapping {KEY: values} or a list of 'KEY=v1,v2'")
    return SweepGrid(tuple(axes))


def _canonical(data) -> str:
    return json.dumps(data, sort_keys=True, default=str)


def _pair_key(data: Mapping, base_dir: str) -> str:
    """What the built pair depends on: arms, object, gravity, joint dynamics, servo armature."""
    task, servo = data.get("task", {}), data.get("servo", {})
    return _canonical(
        {
            "base_dir": base_dir,
            "arm": data.get("arm"),
            "object": data.get("object"),
            "gravity": task.get("gravity"),
            "joint_dynamics": task.get("joint_dynamics"),
            "gear_ratio": servo.get("gear_ratio"),
            "rotor_inertia": servo.get("rotor_inertia"),
        }
    )


@dataclass(frozen=True, eq=False)
class ConfigPoint:
    """One point of a configuration sweep.

    Attributes:
        values: The grid values of this point, ``((name, value), ...)`` in axis order.
        law: ``"paper"`` or ``"integral"``.
        data: The configuration's data with this point's values (checked by the parser).
        base_dir: The configuration's folder (its relative paths).
        source: The configuration file.
        bounds: Stability and wall-time bounds.
        model_name: The links' models (``sweep.csv``'s ``model`` column).
        pair_key: What names the built pair in the cache (:func:`cached_pair`).
    """

    values: tuple[tuple[str, float], ...]
    law: str
    data: Mapping
    base_dir: str
    source: str
    bounds: StabilityBounds
    model_name: str
    pair_key: str

    def identity(self) -> str:
        """Canonical JSON of everything that determines the result (the resume key)."""
        bounds = {k: v for k, v in vars(self.bounds).items() if k != "max_wall_time"}
        return _canonical(
            {"config": self.source, "data": self.data, "law": self.law, "bounds": bounds}
        )

    def config(self):
        """The point's :class:`~flexarm.control.config.loader.PairConfig`."""
        return parse_config(self.data, self.base_dir, Path(self.source))

    def run(self) -> PointResult:
        """Run the point (:func:`run_config_point`)."""
        return run_config_point(self)


def _override_links(data: dict, over: Mapping) -> dict:
    """Every link table with ``model``/``segments``/``torsion`` of ``over`` set."""
    for arm in data.get("arm", []) or []:
        for entry in arm.get("link", []) or []:
            entry.update(over)
    return data


def make_config_points(
    config: str | Path,
    grid,
    law: str | None = None,
    bounds: StabilityBounds | None = None,
    model: str | None = None,
    segments: int | None = None,
    torsion: bool | None = None,
) -> tuple[SweepGrid, list[ConfigPoint]]:
    """The grid and its points over a configuration, each point's configuration validated.

    Args:
        config: The configuration file.
        grid: ``["KEY=v1,v2", ...]``, ``{KEY: values}`` or a :class:`SweepGrid`.
        law: The force law (default: the configuration's ``[task] law``).
        bounds: Stability and wall-time bounds.
        model, segments, torsion: Override every link's (``--model``, ...; ``None``: keep).

    Raises:
        InvalidInputError: a key the configuration does not have (with the closest
            keys), a non-numeric key, a law other than ``paper``/``integral``, or a
            value the configuration's parser refuses (named as in the file).
    """
    path = Path(config)
    data = read_toml(path, field_error("config", path, "a TOML configuration file"))
    base_dir = str(path.resolve().parent)
    grid = config_grid(grid)
    keys = configuration_keys(data, base_dir)
    names = {a.name: check_key(a.name, keys) for a in grid.axes}
    over = {k: v for k, v in (("model", model), ("segments", segments)) if v is not None}
    over.update({"torsion": True} if torsion else {})
    if law is not None and law not in ("paper", "integral"):
        raise InvalidInputError("law", law, "'paper' or 'integral'")
    bounds = bounds or StabilityBounds()
    points = []
    for values in grid.points():
        point_data = with_values(data, {names[n]: v for n, v in values.items()}, keys, base_dir)
        if over:
            point_data = _override_links(inline_specs(point_data, base_dir), over)
        parsed = parse_config(point_data, base_dir, path.resolve())
        models = sorted({s.model for arm in parsed.arms for s in arm.links}) or ["rigid"]
        points.append(
            ConfigPoint(
                tuple((str(k), float(v)) for k, v in values.items()),
                law or parsed.law,
                point_data,
                base_dir,
                str(path.resolve()),
                bounds,
                "+".join(models),
                _pair_key(point_data, base_dir),
            )
        )
    return grid, points


_PAIRS: dict = {}


def cached_pair(key: str, config):
    """The built pair of ``config``, built on the first call with ``key`` in this process."""
    from flexarm.control.config.pair import build_pair

    pair = _PAIRS.get(key)
    if pair is None:
        pair = _PAIRS[key] = build_pair(config)
    return pair


def _radius(pair, servo, config, law: str, key: str) -> float:
    """The sampled hybrid loop's spectral radius (NaN for a user's law or a compliant grasp)."""
    from flexarm.control.sweep.linear import sampled_loop_radius

    if config.grasp != "rigid" or config.controller not in (None, "hybrid", "qp"):
        return math.nan
    return sampled_loop_radius(pair.system, key, servo.gain, config.experiment, law)


def _judge(system):
    """The metrics of a configuration's run: a compliant run that lost the box failed."""

    def judge(result, experiment, bounds, radius):
        if hasattr(result, "base"):  # the compliant grasp
            from flexarm.control.outputs.summary import summarize

            summary = summarize(system, result, experiment)
            if summary.ended_early:
                return PointMetrics.failed(f"ended early: {summary.reason}", radius)
            result = result.base
        return point_metrics(result, experiment, bounds, radius)

    return judge


def run_config_point(point: ConfigPoint) -> PointResult:
    """Run ``point`` as ``flexarm run`` runs its configuration, on this process's cached pair.

    Never raises for a diverging run: the failure becomes the metrics' reason.
    """
    from flexarm.control.config.pair import config_controller, config_plant, pair_servo
    from flexarm.control.sweep import runner

    config = point.config()
    pair = cached_pair(point.pair_key, config)
    servo = pair_servo(pair.system, config)
    start = time.perf_counter()
    radius = _radius(pair, servo, config, point.law, point.pair_key)
    plant, contact = config_plant(config)

    def run():
        return runner.run_experiment(
            pair.system,
            point.law,
            config.experiment,
            servo=servo,
            controller=config_controller(config),
            plant=plant,
            contact=contact,
        )

    metrics = bounded_metrics(run, config.experiment, point.bounds, radius, _judge(pair.system))
    return PointResult(point, metrics, time.perf_counter() - start)
