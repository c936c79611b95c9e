"""Parallel rollouts on one machine: a batch of independent points on worker processes.

:func:`run_batch` runs a list of sweep points (:class:`~flexarm.control.sweep.runner.SweepPoint`,
:class:`~flexarm.control.sweep.config_sweep.ConfigPoint`, or any picklable object with a
``run()`` returning a :class:`~flexarm.control.sweep.runner.PointResult`) on ``workers``
processes of this machine and returns their results in the input order. It is what
``flexarm sweep`` uses without ``--scheduler`` (Dask stays the way across machines:
:mod:`~flexarm.control.sweep.driver`).

**The same results as one by one.** Each worker runs a point with
:func:`~flexarm.control.sweep.runner.execute_point`, the very function a serial loop
calls, on its own cached system (:func:`~flexarm.control.sweep.systems.cached_system`,
built once per distinct model per worker). A run does not depend on what ran before it
on the same system, so a point's metrics are bit for bit those of the point run alone
(``tests/test_batch.py`` compares every metric of the same points run both ways).

**Processes.** The workers are forked from a *fork server* (``multiprocessing``'s
``forkserver`` context; ``spawn`` where there is none), a process started once, with
one BLAS/OpenMP thread (``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1``),
that has imported flexarm: a worker then starts in milliseconds, and nothing is ever
forked from a process whose BLAS or kernel threads run (which can deadlock). As with
any ``spawn``/``forkserver`` pool, a script that calls :func:`run_batch` needs the
``if __name__ == "__main__":`` idiom (each worker imports the script's main module).

**One BLAS thread, also for one worker.** A multi-threaded BLAS may round an
eigenvalue solve (the point's linear-loop spectral radius) differently in its last
bits; the workers run single-threaded, as Dask's workers do, so a sweep's results are
the same for every ``workers`` (one included) and the same as Dask's, and bit for bit
those of the points run one by one in a process with one BLAS thread.

**Errors.** A diverging run is a failed row already (:func:`~flexarm.control.sweep.runner.bounded_metrics`);
any other exception of a point, a point that cannot be pickled, or a worker that dies
(killed, out of memory) is also a failed row naming it, never a traceback.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager

import numpy as np

from flexarm.control.sweep.metrics import PointMetrics
from flexarm.control.sweep.runner import PointResult, execute_point
from flexarm.exceptions import InvalidInputError

__all__ = ["THREAD_VARIABLES", "BatchPool", "check_workers", "default_workers", "run_batch"]

#: Environment variables that hold each worker's BLAS/OpenMP libraries to one thread.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def default_workers() -> int:
    """The cores this process may run on (``os.sched_getaffinity``; else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def check_workers(workers) -> int:
    """``workers`` as an int (``None``: :func:`default_workers`).

    Raises:
        InvalidInputError: ``workers`` not an integer >= 1.
    """
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise InvalidInputError("workers", workers, "an integer >= 1")
    return int(workers)


def run_point_safely(point) -> PointResult:
    """:func:`execute_point`, with any exception a failed row (what a worker runs)."""
    try:
        return execute_point(point)
    except Exception as exc:  # a row, not a traceback through the pool
        return failed_result(point, f"{type(exc).__name__}: {exc}")


def failed_result(point, reason: str) -> PointResult:
    """A failed row of ``point``: NaN metrics, ``stable=False``, the reason, no wall time."""
    return PointResult(point, PointMetrics.failed(reason), math.nan)


class BatchPool:
    """Worker processes kept for several batches (module docstring); a context manager.

    Each worker keeps its cached systems from one batch to the next, so the batches of
    an identification or of a sweep in parts pay the model build once per worker.

    Args:
        workers: Worker processes (default: :func:`default_workers`).

    Raises:
        InvalidInputError: ``workers`` not an integer >= 1.
    """

    def __init__(self, workers: int | None = None):
        self.workers = check_workers(workers)
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> BatchPool:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        """Start the fork server and the pool (if not running)."""
        if self._pool is None:
            with _single_threaded_environment():
                self._pool = ProcessPoolExecutor(
                    self.workers, mp_context=_context(), initializer=_init_worker
                )

    def close(self) -> None:
        """Stop the workers (points not started are dropped)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def run(self, points: Sequence, on_result=None) -> list[PointResult]:
        """Every point on the workers; results in input order (see :func:`run_batch`)."""
        points = list(points)
        results: list[PointResult | None] = [None] * len(points)
        if not points:
            return []
        self.start()
        futures = {self._pool.submit(run_point_safely, p): i for i, p in enumerate(points)}
        broken = False
        try:
            for future in as_completed(futures):
                i = futures[future]
                results[i] = _outcome(future, points[i])
                broken |= not future.cancelled() and isinstance(
                    future.exception(), BrokenProcessPool
                )
                if on_result is not None:
                    on_result(i, results[i])
        finally:
            for future in futures:
                future.cancel()
            if broken:  # a dead worker breaks the pool: the next batch starts a new one
                self.close()
        return results


def run_batch(
    points: Sequence,
    workers: int | None = None,
    on_result: Callable[[int, PointResult], None] | None = None,
) -> list[PointResult]:
    """Run every point on ``workers`` processes of this machine; results in input order.

    Args:
        points: Sweep points (module docstring).
        workers: Worker processes (default: :func:`default_workers`; never more than
            the points). One worker runs them one by one, in a worker process too, so
            that a sweep's results never depend on ``workers``.
        on_result: Called as ``on_result(index, result)`` as each point finishes
            (in completion order), e.g. to record it.

    Raises:
        InvalidInputError: ``workers`` not an integer >= 1.
    """
    points = list(points)
    workers = check_workers(workers)
    if not points:
        return []
    with BatchPool(min(workers, len(points))) as pool:
        return pool.run(points, on_result)


def _outcome(future, point) -> PointResult:
    """The future's result; a failed row if the point could not be sent or its worker died."""
    try:
        return future.result()
    except BrokenProcessPool as exc:
        return failed_result(point, f"worker process died ({exc})")
    except Exception as exc:  # e.g. the point could not be pickled
        return failed_result(point, f"{type(exc).__name__}: {exc}")


def _context():
    """The ``forkserver`` context preloaded with this module (``spawn`` without one)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([__name__])
    return ctx


@contextmanager
def _single_threaded_environment():
    """:data:`THREAD_VARIABLES` set to 1 while the fork server (and pool) start, then restored."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        if "forkserver" in multiprocessing.get_all_start_methods():
            from multiprocessing import forkserver

            _context()  # its preload set before the server starts
            forkserver.ensure_running()
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _init_worker() -> None:
    """One BLAS/OpenMP thread in a worker's own children too (the libraries read them at load)."""
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
