"""One sweep point: its definition, and running it with a bounded wall time.

A :class:`SweepPoint` is everything one run needs: the law, the model
(:class:`~flexarm.control.sweep.systems.ModelKey`), the full
:class:`~flexarm.control.Experiment` and the stability bounds. It is what the
driver sends to a Dask worker; :func:`run_point` runs it there with
:func:`flexarm.control.run_experiment` on the worker's cached system.

**A diverging run is a result.** A run that raises a flexarm error (ProxSuite
failing on a diverging state, a singular Jacobian, non-finite sensor values),
an arithmetic or linear-algebra error, or that runs past
``bounds.max_wall_time``, is reported with ``stable = False`` and the error as
its reason; on diverging ADAM runs ProxSuite fails within a fraction of a
second of simulated time, so they stop early. Inputs are validated before a
sweep starts (:func:`make_point`), so an error during the run is the run's.

**Time bound.** :func:`flexarm.control.run_experiment` has no stop hook, so the
bound is enforced from a timer thread that raises an exception in the running
thread (CPython's ``PyThreadState_SetAsyncExc``); it takes effect at the next
Python bytecode, i.e. within one physics step.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import threading
import time
import warnings
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flexarm.control.laws.hybrid import LAWS
from flexarm.control.scenario.run import Experiment, run_experiment
from flexarm.control.sweep.grid import EXPERIMENT_NAMES, MODEL_NAMES, check_grid_value
from flexarm.control.sweep.linear import loop_spectral_radius
from flexarm.control.sweep.metrics import PointMetrics, StabilityBounds, point_metrics
from flexarm.control.sweep.systems import ModelKey, cached_system
from flexarm.exceptions import FlexarmError, FlexarmWarning, InvalidInputError

__all__ = ["TIMEOUT_REASON", "PointResult", "SweepPoint", "make_point", "run_point"]


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        values: The grid values of this point, ``((name, value), ...)`` in axis order.
        law: ``"paper"`` or ``"integral"``.
        model: The cooperative system to run on.
        experiment: The full scenario parameters.
        bounds: Stability bounds and the wall-time bound.
    """

    values: tuple[tuple[str, float], ...]
    law: str
    model: ModelKey
    experiment: Experiment
    bounds: StabilityBounds

    def identity(self) -> str:
        """Canonical JSON of everything that determines the result (the resume key).

        The wall-time bound is left out: it does not change a finished run (the
        journal never reuses a point that was stopped by it).
        """
        exp = dataclasses.asdict(self.experiment)
        exp["selection"] = [float(x) for x in exp["selection"]]
        bounds = dataclasses.asdict(self.bounds)
        del bounds["max_wall_time"]
        model = dataclasses.asdict(self.model)
        if not model["torsion"]:  # journals written before torsion existed stay valid
            del model["torsion"]
        return json.dumps(
            {
                "law": self.law,
                "model": model,
                "experiment": exp,
                "bounds": bounds,
            },
            sort_keys=True,
        )


def make_point(
    values: Mapping[str, float],
    law: str = "paper",
    model: str = "paper",
    experiment: Experiment | None = None,
    bounds: StabilityBounds | None = None,
    segments: int = 10,
    torsion: bool = False,
) -> SweepPoint:
    """A validated :class:`SweepPoint`: ``experiment`` and the default model with ``values`` set.

    ``model`` and ``segments`` choose the link model (:data:`~flexarm.control.sweep.systems.MODEL_VARIANTS`).

    Raises:
        InvalidInputError: For an unknown name or law, a value out of range, or a
            ``control_period`` that is not a whole multiple of ``physics_step``.
    """
    if law not in LAWS:
        raise InvalidInputError("law", law, f"one of {LAWS}")
    base = experiment or Experiment()
    if not isinstance(base, Experiment):
        raise InvalidInputError("experiment", base, "an Experiment")
    exp_changes, model_changes = {}, {}
    for name, value in values.items():
        if name in EXPERIMENT_NAMES:
            exp_changes[name] = check_grid_value(name, value)
        elif name in MODEL_NAMES:
            model_changes[name] = check_grid_value(name, value)
        else:
            names = ", ".join(EXPERIMENT_NAMES + MODEL_NAMES)
            raise InvalidInputError("grid", name, f"a name among {names}")
    exp = dataclasses.replace(base, **exp_changes)
    exp.steps_per_sample()
    for name in EXPERIMENT_NAMES:
        check_grid_value(name, getattr(exp, name))
    return SweepPoint(
        tuple((str(k), float(v)) for k, v in values.items()),
        law,
        ModelKey(model, segments=segments, torsion=torsion, **model_changes),
        exp,
        bounds or StabilityBounds(),
    )


class PointResult(NamedTuple):
    """A finished point.

    Attributes:
        point: The point.
        metrics: Its metrics (NaN with ``stable=False`` if the run stopped early).
        wall_time: Run time of the point on its worker, system build excluded [s].
    """

    point: SweepPoint
    metrics: PointMetrics
    wall_time: float


#: Start of the reason of a point stopped by its wall-time bound.
TIMEOUT_REASON = "time limit"


class _PointTimeout(Exception):
    """Raised in the running thread when a point passes its wall-time bound."""


@contextmanager
def _time_limit(seconds: float):
    """Raise :class:`_PointTimeout` in this thread if the block runs longer than ``seconds``."""
    thread_id = ctypes.c_ulong(threading.get_ident())
    lock = threading.Lock()
    active = [True]

    def fire():
        with lock:
            if active[0]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(
                    thread_id, ctypes.py_object(_PointTimeout)
                )

    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with lock:
            active[0] = False
        timer.cancel()


def run_point(point: SweepPoint) -> PointResult:
    """Run ``point`` with :func:`run_experiment` on this process's cached system.

    Never raises for a diverging run: the failure becomes the metrics' reason.
    """
    system = cached_system(point.model)
    start = time.perf_counter()
    radius = loop_spectral_radius(system, point)
    try:
        with (
            _time_limit(point.bounds.max_wall_time),
            np.errstate(all="ignore"),
            warnings.catch_warnings(),
        ):
            # The sweep judges the deflections itself (StabilityBounds.max_deflection).
            warnings.simplefilter("ignore", FlexarmWarning)
            result = run_experiment(system, point.law, point.experiment)
        metrics = point_metrics(result, point.experiment, point.bounds, radius)
    except _PointTimeout:
        metrics = PointMetrics.failed(
            f"{TIMEOUT_REASON}: stopped after {point.bounds.max_wall_time:g} s of wall time"
        )
    except (FlexarmError, ArithmeticError, np.linalg.LinAlgError) as exc:
        metrics = PointMetrics.failed(f"{type(exc).__name__}: {exc}", radius)
    return PointResult(point, metrics, time.perf_counter() - start)
