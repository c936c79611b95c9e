"""A sweep on disk: the journal of finished points (resume) and ``sweep.csv``.

Each finished point is appended to ``sweep.points.jsonl`` in the output folder
as soon as it arrives, one JSON line keyed by the point's identity (its law,
model, full experiment and bounds, :meth:`SweepPoint.identity`) and flushed to
the operating system, so an interrupted sweep loses at most the points that
were running. A new sweep in the same folder reuses every journal entry whose
identity matches one of its points (except points stopped by the wall-time
bound, which run again) and computes only the others; entries of
other sweeps stay in the journal untouched. A torn last line (the process
killed while writing) is cut before the next record is appended, and an
unreadable or mistyped line is skipped with a warning naming its line number
(see :class:`Journal`). Floats are written with ``repr`` and read back exactly.

``sweep.csv`` holds one row per point of the grid, in grid order: the grid
values, ``law``, ``model``, the :data:`~flexarm.control.sweep.metrics.METRIC_NAMES`
and ``wall_time`` [s]; ``stable`` is ``true``/``false``.
"""

from __future__ import annotations

import csv
import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

from flexarm.control.sweep.metrics import METRIC_NAMES, PointMetrics
from flexarm.control.sweep.runner import TIMEOUT_REASON, PointResult
from flexarm.exceptions import FlexarmWarning
from flexarm.input_checks import check_output_dir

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

    A journal never loses a finished point:

    * **records are atomic**: each is one ``os.write`` of one whole line to a
      file opened with ``O_APPEND``, then ``fsync``; a process killed in the
      middle leaves at most a torn last line;
    * **a torn tail is cut** before the first append of a new sweep (the
      bytes after the last newline; if they hold a whole record, it is kept
      and terminated instead), so the next record never lands on a fragment;
    * **unreadable or mistyped lines are skipped** with a
      :class:`~flexarm.exceptions.FlexarmWarning` naming the line number (bad
      JSON, non-UTF-8 bytes, a missing key, a value of the wrong type); the
      point they held runs again.

    Args:
        directory: The sweep's output folder (created if missing).

    Raises:
        InvalidInputError: ``directory`` is a file or cannot be created.
    """

    def __init__(self, directory: str | Path):
        folder = check_output_dir("out_dir", directory)
        self.path = folder / JOURNAL_NAME
        self._repaired = False

    def load(self) -> dict[str, tuple[PointMetrics, float]]:
        """Finished points by identity: ``(metrics, wall_time)``; the last entry wins.

        Points stopped by the wall-time bound are left out (they run again).
        """
        done: dict[str, tuple[PointMetrics, float]] = {}
        if not self.path.is_file():
            return done
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            torn = number == len(lines)  # no newline after it
            try:
                key, metrics, wall = _parse_entry(raw)
            except ValueError as exc:
                if not torn:
                    warnings.warn(
                        f"{self.path}: line {number} skipped ({exc}); its point runs again",
                        FlexarmWarning,
                        stacklevel=2,
                    )
                continue
            if metrics.reason.startswith(TIMEOUT_REASON):
                continue  # stopped by the wall-time bound: run it again
            done[key] = (metrics, wall)
        return done

    def repair(self) -> None:
        """Cut a torn tail (bytes after the last newline), or terminate it if it is whole."""
        self._repaired = True
        if not self.path.is_file():
            return
        with open(self.path, "rb+") as fh:
            data = fh.read()
            if not data or data.endswith(b"\n"):
                return
            cut = data.rfind(b"\n") + 1
            try:
                _parse_entry(data[cut:])
            except ValueError:
                fh.truncate(cut)
            else:
                fh.seek(0, os.SEEK_END)
                fh.write(b"\n")
            fh.flush()
            os.fsync(fh.fileno())

    def append(self, result: PointResult) -> None:
        """Record one finished point: one atomic write of one line, flushed to disk."""
        if not self._repaired:
            self.repair()
        entry = {
            "id": result.point.identity(),
            "values": [list(v) for v in result.point.values],
            "metrics": result.metrics._asdict(),
            "wall_time": result.wall_time,
        }
        line = (json.dumps(entry) + "\n").encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, line)
            if written != len(line):  # pragma: no cover - a full disk
                raise OSError(f"short write to {self.path}: {written} of {len(line)} bytes")
            os.fsync(fd)
        finally:
            os.close(fd)


_BOOL_METRICS = ("stable", "run_stable")
_FLOAT_METRICS = tuple(n for n in METRIC_NAMES if n not in (*_BOOL_METRICS, "reason"))


def _parse_entry(raw: bytes) -> tuple[str, PointMetrics, float]:
    """``(identity, metrics, wall_time)`` of one journal line; ``ValueError`` says what is wrong."""
    try:
        entry = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON: {exc.msg} at column {exc.colno}") from None
    if not isinstance(entry, dict):
        raise ValueError("not a JSON object")
    key, metrics, wall = entry.get("id"), entry.get("metrics"), entry.get("wall_time")
    if not isinstance(key, str):
        raise ValueError("'id' is not a string")
    if not isinstance(metrics, dict) or set(metrics) != set(METRIC_NAMES):
        raise ValueError(f"'metrics' is not an object with the keys {', '.join(METRIC_NAMES)}")
    for name in _FLOAT_METRICS:
        value = metrics[name]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"metrics.{name} = {value!r} is not a number")
    for name in _BOOL_METRICS:
        if not isinstance(metrics[name], bool):
            raise ValueError(f"metrics.{name} = {metrics[name]!r} is not true/false")
    if not isinstance(metrics["reason"], str):
        raise ValueError(f"metrics.reason = {metrics['reason']!r} is not a string")
    if isinstance(wall, bool) or not isinstance(wall, int | float) or not wall >= 0:
        raise ValueError(f"wall_time = {wall!r} is not a number >= 0")
    values = {n: float(metrics[n]) if n in _FLOAT_METRICS else metrics[n] for n in METRIC_NAMES}
    return key, PointMetrics(**values), float(wall)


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
