"""The sweep journal (``control/sweep/store.py``): it never loses a finished point.

The kill test runs a real sweep (an in-process Dask cluster, so SIGKILL ends
all of it) in a child process, kills it at a random moment, resumes, 20
times in a row; the children come from a forkserver that imported flexarm
once, so each costs only the sweep itself. The final ``sweep.csv`` must equal
an uninterrupted sweep's (wall times aside) and the journal must hold each
point once: no finished point ran twice.
"""

from __future__ import annotations

import csv
import itertools
import json
import multiprocessing
import os
import signal
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from flexarm.control import Experiment
from flexarm.control.sweep import run_sweep
from flexarm.control.sweep.metrics import PointMetrics
from flexarm.control.sweep.runner import PointResult, make_point
from flexarm.control.sweep.store import CSV_NAME, JOURNAL_NAME, Journal
from flexarm.exceptions import FlexarmWarning

#: The cheapest meaningful run: four control samples of the paper law on ADAM.
TINY = Experiment(duration=0.06, motion_duration=0.06)
GRID = {"K_hp": tuple(np.round(np.linspace(0.02, 1.2, 30), 6))}


def _sweep(out: str) -> None:
    """A full sweep of GRID into ``out`` on a one-thread in-process cluster."""
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as c:
        run_sweep(GRID, out, experiment=TINY, client=c, progress=False, plot=False)


def _lines(path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def _rows(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in row.items() if k != "wall_time"} for row in csv.DictReader(fh)]


def _assert_same_table(rows, reference) -> None:
    """Equal tables: every run metric bit for bit (same code, same inputs); the spectral
    radius to 1e-9 relative, since the eigenvalue solve of another process (another
    BLAS thread count) may round differently (observed: the last digits)."""
    assert len(rows) == len(reference)
    for row, ref in zip(rows, reference, strict=True):
        assert row.keys() == ref.keys()
        for key, value in row.items():
            if key == "spectral_radius":
                assert float(value) == pytest.approx(float(ref[key]), rel=1e-9), key
            else:
                assert value == ref[key], (key, row["K_hp"])


def _result(k_hp: float, value: float) -> PointResult:
    point = make_point({"K_hp": k_hp}, experiment=TINY)
    metrics = PointMetrics(value, 0.5, value - 10, 0.0, 0.1, 1.0, 1e-3, 1e-9, True, "")
    return PointResult(point, metrics, 0.01)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    _sweep(str(out))
    return _rows(out / CSV_NAME)


def _kill_loop(out: str, tries: int, seed: int, conn) -> None:
    """In a fresh process: warm the caches, then fork a sweep ``tries`` times and SIGKILL it.

    Each child is killed at a random moment once it has recorded a point of its
    own (so every try ends mid-sweep: before, during or after another record).
    Sends the journal's line count after each try.
    """
    from flexarm.control.sweep.linear import loop_spectral_radius
    from flexarm.control.sweep.systems import cached_system

    point = make_point({"K_hp": 0.4}, experiment=TINY)
    loop_spectral_radius(cached_system(point.model), point)  # children inherit both caches
    journal = Path(out) / JOURNAL_NAME
    rng = np.random.default_rng(seed)
    counts = []
    for _ in range(tries):
        before = _lines(journal)
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            try:
                _sweep(out)
            finally:
                os._exit(0)
        deadline = time.monotonic() + 60.0
        while _lines(journal) <= before and time.monotonic() < deadline:
            if os.waitpid(pid, os.WNOHANG) != (0, 0):
                break
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 0.02))
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        else:
            os.waitpid(pid, 0)
        counts.append(_lines(journal))
    conn.send(counts)


def test_sigkill_and_resume_20_times(tmp_path, reference):
    ctx = multiprocessing.get_context("spawn")
    receive, send = ctx.Pipe(duplex=False)
    killer = ctx.Process(target=_kill_loop, args=(str(tmp_path), 20, 18, send))
    killer.start()
    counts = receive.recv()
    killer.join(60)
    assert killer.exitcode == 0
    print(f"journal lines after each of the 20 kills: {counts}")
    assert 0 < counts[0] and counts[-1] < len(GRID["K_hp"])  # each try killed mid-sweep
    assert all(a < b for a, b in itertools.pairwise(counts))  # each made progress
    _sweep(str(tmp_path))  # the resume that finishes it
    _assert_same_table(_rows(tmp_path / CSV_NAME), reference)
    journal = (tmp_path / JOURNAL_NAME).read_text().splitlines()
    ids = [json.loads(line)["id"] for line in journal]
    assert len(ids) == len(set(ids)) == len(GRID["K_hp"])  # no finished point ran twice


def test_torn_tail_is_cut_before_appending(tmp_path):
    j = Journal(tmp_path)
    j.append(_result(0.1, 9.0))
    whole = j.path.read_bytes()
    j.path.write_bytes(whole + whole[: len(whole) // 2])  # killed mid-write
    j = Journal(tmp_path)
    j.append(_result(0.2, 8.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        done = Journal(tmp_path).load()
    assert sorted(m.F_rx_last for m, _ in done.values()) == [8.0, 9.0]
    assert j.path.read_bytes().count(b"\n") == 2


def test_whole_record_without_newline_is_kept(tmp_path):
    j = Journal(tmp_path)
    j.append(_result(0.1, 9.0))
    j.path.write_bytes(j.path.read_bytes().rstrip(b"\n"))
    j = Journal(tmp_path)
    j.append(_result(0.2, 8.0))
    assert len(Journal(tmp_path).load()) == 2


@pytest.mark.parametrize(
    "bad, why",
    [
        (b"\xff\xfe\x00garbage", "not UTF-8"),
        (b"{not json", "not JSON"),
        (b"[1, 2]", "not a JSON object"),
        (b'{"id": 3}', "'id'"),
    ],
)
def test_bad_lines_skipped_with_their_line_number(tmp_path, bad, why):
    j = Journal(tmp_path)
    j.append(_result(0.1, 9.0))
    with open(j.path, "ab") as fh:
        fh.write(bad + b"\n")
    j.append(_result(0.2, 8.0))
    with pytest.warns(FlexarmWarning, match=f"line 2 skipped.*{why}"):
        done = Journal(tmp_path).load()
    assert len(done) == 2


@pytest.mark.parametrize(
    "field, value",
    [("F_rx_last", "9.0"), ("stable", 1), ("reason", None), ("N_rz_last", True)],
)
def test_mistyped_metrics_skipped(tmp_path, field, value):
    j = Journal(tmp_path)
    j.append(_result(0.1, 9.0))
    entry = json.loads(j.path.read_text())
    entry["metrics"][field] = value
    j.path.write_text(json.dumps(entry) + "\n")
    with pytest.warns(FlexarmWarning, match=f"line 1 skipped.*metrics.{field}"):
        assert Journal(tmp_path).load() == {}


def test_mistyped_line_reruns_its_point(tmp_path):
    """The point of a skipped line is computed again by the next sweep."""
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as c:
        grid = {"K_hp": (0.2, 0.4)}
        run_sweep(grid, tmp_path, experiment=TINY, client=c, progress=False, plot=False)
        j = Journal(tmp_path)
        lines = j.path.read_text().splitlines()
        entry = json.loads(lines[0])
        entry["wall_time"] = "fast"
        j.path.write_text(json.dumps(entry) + "\n" + lines[1] + "\n")
        with pytest.warns(FlexarmWarning, match="line 1 skipped"):
            s = run_sweep(grid, tmp_path, experiment=TINY, client=c, progress=False, plot=False)
    assert (s.computed, s.reused) == (1, 1)
