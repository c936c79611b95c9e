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
import json
import multiprocessing
import time
import warnings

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
GRID = {"K_hp": tuple(np.round(np.linspace(0.02, 1.2, 60), 6))}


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


def _result(k_hp: float, value: float) -> PointResult:
    point = make_point({"K_hp": k_hp}, experiment=TINY)
    metrics = PointMetrics(value, 0.5, value - 10, 0.0, 0.1, 1.0, 1e-3, 1e-9, True, "")
    return PointResult(point, metrics, 0.01)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    _sweep(str(out))
    return _rows(out / CSV_NAME)


def test_sigkill_and_resume_20_times(tmp_path, reference):
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["flexarm.control.sweep", "distributed", __name__])
    out = str(tmp_path)
    rng = np.random.default_rng(18)
    journal = tmp_path / JOURNAL_NAME
    kills, counts = 0, []
    for _ in range(20):
        before = _lines(journal)
        child = ctx.Process(target=_sweep, args=(out,))
        child.start()
        # Kill at a random moment once this try has recorded a point (so every try
        # is killed mid-sweep, before, during or after another record is written).
        deadline = time.monotonic() + 60.0
        while child.is_alive() and _lines(journal) <= before and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 0.02))
        if child.is_alive():
            child.kill()  # SIGKILL
            kills += 1
        child.join(30)
        assert child.exitcode is not None
        counts.append(_lines(journal))
    child = ctx.Process(target=_sweep, args=(out,))
    child.start()
    child.join(120)
    assert child.exitcode == 0
    print(f"kills {kills}, journal lines after each try {counts}")
    assert kills == 20 and counts[-1] < len(GRID["K_hp"])  # every try killed mid-sweep
    assert _rows(tmp_path / CSV_NAME) == reference
    ids = [json.loads(line)["id"] for line in journal.read_text().splitlines()]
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
