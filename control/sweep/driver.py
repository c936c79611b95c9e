"""``flexarm sweep``: run a grid of experiments on this machine's cores or Dask, resumably.

:func:`run_sweep` validates every point first, reuses the points already in
the output folder's journal (:mod:`~flexarm.control.sweep.store`), runs the
others and records each one as it finishes, then writes
``sweep.csv`` and ``sweep.png``.

The points run, in this order of precedence: on a Dask ``client`` the caller
passes; on the scheduler at ``scheduler`` (e.g. ``tcp://10.0.0.5:8786``, started
with ``dask scheduler`` and ``dask worker`` on any machines that have flexarm
installed); or on ``workers`` single-threaded processes of this machine
(:func:`~flexarm.control.sweep.batch.run_batch`; default: the cores this process
may use), started and stopped by the sweep, with the same results. Each worker
keeps one system per distinct model
(:func:`~flexarm.control.sweep.systems.cached_system`).
"""

from __future__ import annotations

import re
import socket
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexarm.control.scenario.run import Experiment
from flexarm.control.sweep.batch import check_workers, run_batch
from flexarm.control.sweep.grid import GRID_NAMES, SweepGrid
from flexarm.control.sweep.metrics import METRIC_NAMES, StabilityBounds
from flexarm.control.sweep.runner import PointResult, execute_point, make_point
from flexarm.control.sweep.store import CSV_NAME, Journal, write_sweep_csv
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive

__all__ = ["PNG_NAME", "SweepResult", "connect", "run_sweep"]

#: The figure's file name inside the output folder.
PNG_NAME = "sweep.png"


class SweepResult(NamedTuple):
    """A finished sweep.

    Attributes:
        grid: The grid.
        law: The control law.
        model: The link model variant.
        points: One result per grid point, in grid order.
        computed: Points run by this call.
        reused: Points taken from the journal of an earlier call.
        csv_path: ``sweep.csv``.
        png_path: ``sweep.png`` (None if not plotted).
    """

    grid: SweepGrid
    law: str
    model: str
    points: tuple[PointResult, ...]
    computed: int
    reused: int
    csv_path: Path
    png_path: Path | None

    def column(self, name: str) -> np.ndarray:
        """A grid axis, a metric or ``wall_time`` over the points, as an array."""
        if name in self.grid.names:
            return np.array([dict(r.point.values)[name] for r in self.points])
        if name in METRIC_NAMES:
            return np.array([getattr(r.metrics, name) for r in self.points])
        if name == "wall_time":
            return np.array([r.wall_time for r in self.points])
        raise InvalidInputError(
            "name", name, f"a grid axis {self.grid.names}, a metric or wall_time"
        )


def _as_grid(grid) -> SweepGrid:
    if isinstance(grid, SweepGrid):
        return grid
    if isinstance(grid, Mapping):
        return SweepGrid.from_mapping(grid)
    if isinstance(grid, Sequence) and not isinstance(grid, str | bytes):
        return SweepGrid.from_args(list(grid))
    raise InvalidInputError(
        "grid", grid, "a SweepGrid, a mapping {name: values} or a list of 'NAME=v1,v2,...'"
    )


def connect(scheduler: str, timeout: float = 5.0):
    """A :class:`distributed.Client` of the scheduler at ``scheduler``.

    Raises:
        InvalidInputError: Naming the address if no scheduler answers within
            ``timeout`` [s] or the address is malformed.
    """
    from distributed import Client

    timeout = check_positive("connect_timeout", timeout)
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InvalidInputError("scheduler", scheduler, "an address such as tcp://host:8786")
    _probe(scheduler, timeout)

    class _QuietClient(Client):
        """A Client whose failed connection does not print a traceback when collected."""

        def __del__(self):
            try:
                if getattr(self, "status", "closed") not in ("closed", "newly-created"):
                    self.close(timeout=1)
            except Exception:  # nothing to report from a finalizer
                pass

    try:
        return _QuietClient(scheduler, timeout=timeout, set_as_default=False)
    except MemoryError as exc:
        raise InvalidInputError(
            "scheduler",
            scheduler,
            "the address of a running Dask scheduler (tcp://host:port)",
            "something answers there, but not Dask (its reply was garbage)",
        ) from exc
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise InvalidInputError(
            "scheduler",
            scheduler,
            "the address of a running Dask scheduler (tcp://host:port)",
            f"no connection within {timeout:g} s: {type(exc).__name__}: {exc}",
        ) from exc


_ADDRESS = re.compile(
    r"^(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[^\]]+\]|[^:/\s]+):(?P<port>\d{1,5})$"
)


def _probe(scheduler: str, timeout: float) -> None:
    """Refuse a malformed address, or a TCP one nobody listens on, before any ``Client``.

    A ``Client`` whose connection failed still closes itself from ``__del__``,
    which waits 10 s and prints an ignored ``TimeoutError`` traceback; a plain
    socket connection first avoids making one.
    """
    scheme = scheduler.strip().partition("://")[0] if "://" in scheduler else "tcp"
    if scheme != "tcp":
        return  # inproc, tls, ucx, ws: left to Dask
    m = _ADDRESS.match(scheduler.strip())
    if m is None or not 0 < int(m["port"]) < 65536:
        raise InvalidInputError(
            "scheduler", scheduler, "an address scheme://host:port such as tcp://10.0.0.5:8786"
        )
    host = m["host"].strip("[]")
    try:
        with socket.create_connection((host, int(m["port"])), timeout=timeout) as sock:
            _greeting(sock, scheduler, timeout)
    except OSError as exc:
        reason = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise InvalidInputError(
            "scheduler",
            scheduler,
            "the address of a running Dask scheduler (tcp://host:port)",
            f"no connection within {timeout:g} s: {reason}",
        ) from None


def _greeting(sock, scheduler: str, timeout: float) -> None:
    """Refuse a server that does not greet as a Dask scheduler does (an HTTP server hung the Client).

    A Dask scheduler writes its binary handshake frame as soon as a connection
    is accepted; an HTTP server waits for a request, and a ``Client`` then
    waited for its handshake forever.
    """
    sock.settimeout(timeout)
    try:
        first = sock.recv(8)
    except TimeoutError:
        first = None
    if first and any(b < 9 or 13 < b < 32 or b > 126 for b in first):
        return  # binary: Dask's length-prefixed frame (an SSH or SMTP server greets in text)
    said = "nothing" if first is None else ("closed the connection" if not first else "text")
    raise InvalidInputError(
        "scheduler",
        scheduler,
        "the address of a running Dask scheduler (tcp://host:port)",
        f"something listens there but is not Dask: it said {said} within {timeout:g} s "
        "(a Dask scheduler greets every connection with its handshake at once)",
    )


def run_sweep(
    grid,
    out_dir: str | Path,
    law: str | None = None,
    model: str | None = None,
    segments: int | None = None,
    experiment: Experiment | None = None,
    bounds: StabilityBounds | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    connect_timeout: float = 5.0,
    progress: bool = True,
    plot: bool = True,
    metric: str = "F_rx_error",
    torsion: bool | None = None,
    config: str | Path | None = None,
) -> SweepResult:
    """Run every point of ``grid`` and write ``sweep.csv`` and ``sweep.png`` to ``out_dir``.

    Args:
        grid: A :class:`SweepGrid`, ``{name: values}`` or ``["NAME=v1,v2", ...]``.
        out_dir: Output folder; its journal makes a repeated call resume.
        law: ``"paper"`` or ``"integral"`` (default: ``"paper"``; the configuration's).
        model: Link model variant (default: ``"paper"``; each link's own in a configuration).
        segments: Segments per link of the ``"precise"`` model (default: 10; the links').
        torsion: Twist coordinates of ``beam`` / ``beam2`` / ``beam2c`` links.
        experiment: Values of the parameters the grid does not vary (default
            :class:`Experiment`, the paper's section 6; not with ``config``).
        bounds: Stability and wall-time bounds.
        workers: Worker processes on this machine (default: the cores this process may use).
        scheduler: Address of a running Dask scheduler instead of a local cluster.
        client: A :class:`distributed.Client` to use (the caller keeps ownership).
        connect_timeout: How long to wait for ``scheduler`` [s].
        progress: Show a tqdm progress bar of the points done.
        plot: Write ``sweep.png``.
        metric: Quantity of the heat map (see :func:`~flexarm.control.sweep.plot.plot_sweep`).
        config: A pair configuration: the grid's names are its keys
            (:mod:`~flexarm.control.sweep.config_keys`); default: the ADAM pair.

    Raises:
        InvalidInputError: For a bad grid, law, model or value (before anything
            runs), ``workers`` < 1, both ``workers`` and ``scheduler`` given, or a
            scheduler that does not answer.
    """
    workers = _check_cluster(workers, scheduler, client)
    grid, points = _sweep_points(grid, config, law, (model, segments, torsion), experiment, bounds)
    if plot:
        _check_plot_metric(metric)
    out = Path(out_dir)
    cluster = (workers, scheduler, client, connect_timeout)
    law = points[0].law if points else (law or "paper")
    ordered, computed, reused = _run_points(
        points, Journal(out), cluster, progress, desc=f"sweep [{law}]"
    )
    csv_path = out / CSV_NAME
    write_sweep_csv(csv_path, grid.names, ordered)
    label = points[0].model_name if points else (model or "paper")
    sweep = SweepResult(grid, law, label, ordered, computed, reused, csv_path, None)
    return _plotted(sweep, out, metric) if plot else sweep


def _sweep_points(grid, config, law, models, experiment, bounds) -> tuple[SweepGrid, list]:
    """The grid and its validated points: the ADAM pair's, or a configuration's.

    Args:
        grid: As :func:`run_sweep` takes it.
        config: A configuration file, or ``None`` (ADAM).
        law: The law (``None``: ``"paper"``, or the configuration's).
        models: ``(model, segments, torsion)`` (``None``: the default, or the links' own).
        experiment: The ADAM sweep's base experiment.
        bounds: Stability and wall-time bounds.
    """
    model, segments, torsion = models
    if config is not None:
        from flexarm.control.sweep.config_sweep import make_config_points

        if experiment is not None:
            raise InvalidInputError(
                "experiment", experiment, "None with a configuration (its [task] is the base)"
            )
        return make_config_points(config, grid, law, bounds, model, segments, torsion)
    from flexarm.control.sweep.config_keys import refuse_dotted

    refuse_dotted(grid, GRID_NAMES)
    grid = _as_grid(grid)
    model, segments = model or "paper", 10 if segments is None else segments
    points = [
        make_point(v, law or "paper", model, experiment, bounds, segments, bool(torsion))
        for v in grid.points()
    ]
    return grid, points


def _check_cluster(workers, scheduler, client) -> int | None:
    """Refuse more than one of ``workers``, ``scheduler`` and ``client``; ``workers`` checked.

    Raises:
        InvalidInputError: Two or three of them given, or ``workers`` not an integer >= 1.
    """
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise InvalidInputError(
            "workers", (workers, scheduler), "at most one of workers, scheduler and client"
        )
    return None if workers is None else check_workers(workers)


def _check_plot_metric(metric: str) -> None:
    """Refuse a ``metric`` that ``sweep.png`` cannot draw, before anything runs."""
    from flexarm.control.sweep.plot import check_metric

    check_metric(metric)


def _run_points(
    points: list, journal: Journal, cluster: tuple, progress: bool, desc: str
) -> tuple[tuple[PointResult, ...], int, int]:
    """Every point's result: those in the journal reused, the others computed on the cluster.

    Args:
        points: The sweep's points, in grid order.
        journal: The output folder's journal (each computed point is appended).
        cluster: ``(workers, scheduler, client, connect_timeout [s])``, see :func:`run_sweep`.
        progress: Show a tqdm progress bar.
        desc: The progress bar's text.

    Returns:
        ``(results in grid order, points computed, points reused)``.
    """
    done = journal.load()
    ids = [p.identity() for p in points]
    results: dict[int, PointResult] = {
        i: PointResult(p, *done[k])
        for i, (p, k) in enumerate(zip(points, ids, strict=True))
        if k in done
    }
    pending = [i for i in range(len(points)) if i not in results]
    reused = len(results)
    if pending:
        _compute(points, pending, results, journal, cluster=cluster, progress=progress, desc=desc)
    return tuple(results[i] for i in range(len(points))), len(pending), reused


def _plotted(sweep: SweepResult, out: Path, metric: str) -> SweepResult:
    """``sweep`` with its figure written to ``out / sweep.png`` (and its ``png_path``)."""
    from flexarm.control.sweep.plot import plot_sweep

    plot_sweep(sweep, out / PNG_NAME, metric=metric)
    return sweep._replace(png_path=out / PNG_NAME)


def _compute(points, pending, results, journal, cluster, progress, desc) -> None:
    """Run ``points[pending]``, recording each result as it arrives.

    On this machine's cores (:func:`~flexarm.control.sweep.batch.run_batch`) unless a
    ``scheduler`` or ``client`` names a Dask cluster.
    """
    from tqdm import tqdm

    workers, scheduler, client, timeout = cluster
    with ExitStack() as stack:
        if client is None and scheduler is not None:  # refused before the progress bar shows
            client = stack.enter_context(connect(scheduler, timeout))
        bar = stack.enter_context(
            tqdm(
                total=len(points),
                initial=len(points) - len(pending),
                desc=desc,
                unit="point",
                disable=not progress,
            )
        )

        def record(i: int, result: PointResult) -> None:
            results[i] = result
            journal.append(result)
            bar.update(1)

        todo = [points[i] for i in pending]
        if client is None:
            run_batch(todo, workers, lambda j, result: record(pending[j], result))
        else:
            _compute_on_dask(client, todo, pending, record)


def _compute_on_dask(client, todo: list, pending: list, record) -> None:
    """``todo`` (the points ``pending``) on a Dask ``client``, ``record(i, result)`` as each finishes."""
    from distributed import as_completed

    futures = client.map(execute_point, todo, pure=False)
    index = {f.key: i for f, i in zip(futures, pending, strict=True)}
    try:
        for future in as_completed(futures, loop=client.loop):
            record(index[future.key], future.result())
    finally:
        for f in futures:
            f.cancel()
