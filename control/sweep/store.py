"""A sweep on disk: the journal of finished points (resume) and ``sweep.csv``.

Each finished point is appended to ``sweep.points.jsonl`` in the output folder
as soon as it arrives, one JSON line keyed by the point's identity (its law,
model, full experiment and bounds, :meth:`SweepPoint.identity`) and flushed to
the operating system, so an interrupted sweep loses at most the points that
were running. A new sweep in the same folder reuses every journal entry whose
identity matches one of its points (except points stopped by the wall-time
bound, which run again) and computes only the others; entries of
other sweeps stay in the journal untouched, and a torn last line (the process
killed while writing) is ignored. Floats are written with ``repr`` and read
back exactly.

``sweep.csv`` holds one row per point of the grid, in grid order: the grid
values, ``law``, ``model``, the :data:`~flexarm.control.sweep.metrics.METRIC_NAMES`
and ``wall_time`` [s]; ``stable`` is ``true``/``false``.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from pathlib import Path

from .metrics import METRIC_NAMES, PointMetrics
from .runner import TIMEOUT_REASON, PointResult

__all__ = [
    "CSV_NAME",
    "JOURNAL_NAME",
    "Journal",
    "read_sweep_csv",
    "sweep_columns",
    "write_sweep_csv",
]

#: File names inside a sweep's output folder.
JOURNAL_NAME = "sweep.points.jsonl"
CSV_NAME = "sweep.csv"


class Journal:
    """The append-only record of finished points in ``directory``.

    Args:
        directory: The sweep's output folder (created if missing).
    """

    def __init__(self, directory: str | Path):
        self.path = Path(directory) / JOURNAL_NAME
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def load(self) -> dict[str, tuple[PointMetrics, float]]:
        """Finished points by identity: ``(metrics, wall_time)``; the last entry wins.

        Points stopped by the wall-time bound are left out (they run again).
        """
        done: dict[str, tuple[PointMetrics, float]] = {}
        if not self.path.is_file():
            return done
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    entry = json.loads(line)
                    metrics = PointMetrics(**entry["metrics"])
                    if metrics.reason.startswith(TIMEOUT_REASON):
                        continue  # stopped by the wall-time bound: run it again
                    done[entry["id"]] = (metrics, float(entry["wall_time"]))
                except (ValueError, KeyError, TypeError):
                    continue  # a torn line from an interrupted write
        return done

    def append(self, result: PointResult) -> None:
        """Record one finished point and flush it to the operating system."""
        entry = {
            "id": result.point.identity(),
            "values": [list(v) for v in result.point.values],
            "metrics": result.metrics._asdict(),
            "wall_time": result.wall_time,
        }
        line = json.dumps(entry) + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())


def sweep_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The ``sweep.csv`` header for grid axes ``names``."""
    return (*names, "law", "model", *METRIC_NAMES, "wall_time")


def _cell(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_sweep_csv(path: str | Path, names: Sequence[str], results: Sequence[PointResult]):
    """Write one row per point of ``results`` (grid axes ``names``) to ``path``."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(sweep_columns(names))
        for r in results:
            values = dict(r.point.values)
            row = [values[n] for n in names]
            row += [r.point.law, r.point.model.model, *r.metrics, r.wall_time]
            w.writerow([_cell(x) for x in row])


def _parse(value: str):
    if value in ("true", "false"):
        return value == "true"
    try:
        return float(value)
    except ValueError:
        return value


def read_sweep_csv(path: str | Path) -> list[dict]:
    """The rows of a ``sweep.csv`` as dicts (numbers as floats, ``stable`` as bool).

    ``reason`` stays a string (empty when stable); ``law`` and ``model`` stay strings.
    """
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        for raw in csv.DictReader(fh):
            row = {}
            for k, v in raw.items():
                row[k] = v if k in ("law", "model", "reason") else _parse(v)
            rows.append(row)
    return rows
