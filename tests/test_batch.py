"""Parallel rollouts on one machine (control/sweep/batch.py): the same rows as one by one.

The reference runs the same points one by one with :func:`run_point` in a separate
Python process with one BLAS thread (what the workers have; see the module's
docstring), independent of the pool; every metric must be equal bit for bit.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest

from flexarm.control import Experiment
from flexarm.control.sweep import METRIC_NAMES, make_point
from flexarm.control.sweep.batch import THREAD_VARIABLES, BatchPool, default_workers, run_batch
from flexarm.control.sweep.runner import PointResult
from flexarm.exceptions import InvalidInputError

EXPERIMENT = Experiment(duration=0.3, motion_duration=0.2)
#: Stable, stable, another model, and one the run fails on (a row with a reason).
VALUES = [({"K_hp": 0.3}, "paper"), ({"K_zp": 3.0}, "paper"), ({"K_hp": 0.5}, "beam2"),
          ({"K_hp": 3.0}, "paper")]  # fmt: skip


def _points():
    return [make_point(v, model=m, experiment=EXPERIMENT) for v, m in VALUES]


def _one_by_one(points, tmp_path) -> list:
    """``run_point`` of each point in turn, in a fresh process with one BLAS thread."""
    src, out = tmp_path / "points.pkl", tmp_path / "rows.pkl"
    src.write_bytes(pickle.dumps(points))
    code = textwrap.dedent(f"""
        import pickle
        from flexarm.control.sweep.runner import run_point
        points = pickle.loads(open({str(src)!r}, "rb").read())
        rows = [tuple(run_point(p).metrics) for p in points]
        open({str(out)!r}, "wb").write(pickle.dumps(rows))
    """)
    env = {**os.environ, **dict.fromkeys(THREAD_VARIABLES, "1")}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=600)
    return pickle.loads(out.read_bytes())


def _same(a, b) -> bool:
    """Equal bit for bit (NaN equal to NaN), for a metric of any type."""
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return a == b


@pytest.fixture(scope="module")
def parallel():
    points = _points()
    seen = []
    rows = run_batch(points, workers=2, on_result=lambda i, r: seen.append(i))
    return points, rows, seen


def test_a_batch_gives_the_rows_of_the_points_run_one_by_one(parallel, tmp_path):
    points, rows, _ = parallel
    serial = _one_by_one(points, tmp_path)
    assert any(not r.metrics.stable for r in rows) and any(r.metrics.stable for r in rows)
    for row, reference in zip(rows, serial, strict=True):
        for name, got, want in zip(METRIC_NAMES, row.metrics, reference, strict=True):
            assert _same(got, want), (name, got, want)


def test_the_rows_come_back_in_input_order_each_reported_once(parallel):
    points, rows, seen = parallel
    assert [r.point for r in rows] == points
    assert sorted(seen) == list(range(len(points)))
    assert all(isinstance(r, PointResult) and r.wall_time > 0 for r in rows)


def test_one_worker_gives_the_same_rows_as_two(parallel):
    points, rows, _ = parallel
    alone = run_batch(points[:2], workers=1)
    for a, b in zip(alone, rows[:2], strict=True):
        assert all(_same(x, y) for x, y in zip(a.metrics, b.metrics, strict=True))


@dataclass(frozen=True)
class _Raising:
    """A point whose run raises what is not a flexarm error."""

    def run(self):
        raise RuntimeError("a bug in a user's point")


@dataclass(frozen=True)
class _Dying:
    """A point whose worker process dies."""

    def run(self):
        os._exit(3)


@dataclass(frozen=True)
class _Unpicklable:
    """A point that cannot be sent to a worker."""

    hook: object


def test_an_error_in_a_worker_is_a_failed_row_not_a_traceback():
    rows = run_batch([_Raising(), _Unpicklable(lambda: 0)], workers=2)
    assert [r.metrics.stable for r in rows] == [False, False]
    assert rows[0].metrics.reason.startswith("RuntimeError: a bug in a user's point")
    assert "pickle" in rows[1].metrics.reason.lower()
    assert all(math.isnan(r.metrics.F_rx_last) and math.isnan(r.wall_time) for r in rows)


def test_a_dead_worker_is_a_failed_row_and_the_pool_starts_again():
    points = _points()[:1]
    with BatchPool(2) as pool:
        (dead,) = pool.run([_Dying()])
        assert not dead.metrics.stable and "worker process died" in dead.metrics.reason
        (again,) = pool.run(points)  # a new pool behind the same object
    assert again.metrics.stable


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_integer(workers):
    with pytest.raises(InvalidInputError, match="workers"):
        run_batch(_points()[:1], workers=workers)


def test_the_default_is_the_cores_this_process_may_use():
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    assert default_workers() == (expected or os.cpu_count() or 1)
    assert run_batch([]) == []
