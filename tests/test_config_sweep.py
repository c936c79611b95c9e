"""A sweep over a configuration (control/sweep/config_sweep.py) on the shipped pairs.

Each point is checked against the configuration run as ``flexarm run`` runs it
(:func:`~flexarm.control.config.pair.run_pair` with the key's value written into
the file): the same code on the same inputs, so every metric bit for bit. The
Panda sweep over a link's EI is killed (SIGKILL) after its first point and
resumed: its table equals an uninterrupted run's.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.control.config import run_pair
from flexarm.control.config.loader import parse_config
from flexarm.control.sweep import run_sweep
from flexarm.control.sweep.metrics import point_metrics
from flexarm.control.sweep.store import CSV_NAME, JOURNAL_NAME

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PANDA = EXAMPLES / "panda_pair.toml"
#: The Panda's EI grid: a 2-point grid, 4 control samples each.
PANDA_GRID = ["arm.panda_link4.EI=500,1000", "task.duration=0.04"]


@pytest.fixture(scope="module")
def client():
    import logging

    import distributed

    cluster = distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )
    c = distributed.Client(cluster, timeout=60, set_as_default=False)
    yield c
    c.close(timeout=30)
    cluster.close(timeout=30)


def _rows(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(fh)]


def test_ur5_sweep_over_k_hp_is_flexarm_run_at_each_point(tmp_path, client):
    """The issue's command: ``flexarm sweep examples/ur5_pair.toml --grid K_hp=0.2,0.4``."""
    grid = ["K_hp=0.2,0.4", "task.duration=0.3"]
    sweep = run_sweep(grid, tmp_path, config=EXAMPLES / "ur5_pair.toml", client=client,
                      progress=False, plot=False)  # fmt: skip
    assert sweep.law == "integral" and sweep.model == "paper"
    data = tomllib.loads((EXAMPLES / "ur5_pair.toml").read_text())
    for p in sweep.points:
        values = dict(p.point.values)
        data["task"].update(K_hp=values["K_hp"], duration=values["task.duration"])
        config = parse_config(data, EXAMPLES, EXAMPLES / "ur5_pair.toml")
        out = run_pair(config)
        expected = point_metrics(out.result, config.experiment)
        np.testing.assert_array_equal(np.array(expected[:8], float), np.array(p.metrics[:8], float))
        assert math.isfinite(p.metrics.spectral_radius) and p.metrics.stable


def _sweep(out: str) -> None:
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as c:
        run_sweep(PANDA_GRID, out, config=PANDA, client=c, progress=False, plot=False)


def _lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def test_panda_ei_sweep_resumes_after_sigkill_with_the_uninterrupted_table(tmp_path, client):
    reference = run_sweep(PANDA_GRID, tmp_path / "ref", config=PANDA, client=client,
                          progress=False, plot=False)  # fmt: skip
    assert [dict(p.point.values)["arm.panda_link4.EI"] for p in reference.points] == [500, 1000]
    for p in reference.points:  # a verdict per point: the run's and the linear loop's
        assert isinstance(p.metrics.stable, bool) and 0 < p.metrics.spectral_radius < 1
    out = tmp_path / "killed"
    journal = out / JOURNAL_NAME
    ctx = multiprocessing.get_context("spawn")
    child = ctx.Process(target=_sweep, args=(str(out),))
    child.start()
    deadline = time.monotonic() + 120.0
    while _lines(journal) < 1 and child.is_alive() and time.monotonic() < deadline:
        time.sleep(0.002)
    os.kill(child.pid, signal.SIGKILL)
    child.join(30)
    assert _lines(journal) == 1  # killed mid-sweep: one point of two recorded
    resumed = run_sweep(PANDA_GRID, out, config=PANDA, client=client, progress=False, plot=False)
    assert (resumed.computed, resumed.reused) == (1, 1)
    rows, ref = _rows(out / CSV_NAME), _rows(tmp_path / "ref" / CSV_NAME)
    assert len(rows) == len(ref) == 2
    for row, r in zip(rows, ref, strict=True):
        for key, value in row.items():
            if key == "spectral_radius":  # another process's eigen-solve: last digits
                assert float(value) == pytest.approx(float(r[key]), rel=1e-9)
            else:
                assert value == r[key], key
    ids = [json.loads(line)["id"] for line in journal.read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 2  # no finished point ran twice


def test_cli_sweep_of_a_configuration(tmp_path, capsys, client):
    """The command on the Panda pair, on this module's in-process cluster (no worker processes)."""
    args = ["sweep", str(PANDA), "--grid", "arm.panda_link4.EI=800", "--grid", "task.duration=0.04",
            "--scheduler", client.scheduler.address, "--quiet", "--out", str(tmp_path)]  # fmt: skip
    assert main(args) == 0
    assert "1 points (1 run, 0 reused)" in capsys.readouterr().out
    (row,) = _rows(tmp_path / CSV_NAME)
    assert row["arm.panda_link4.EI"] == "800.0" and row["law"] == "integral"
    assert main(["sweep", str(PANDA), "--grid", "task.law=1", "--out", str(tmp_path)]) == 2
    assert "flexarm: error: grid: got 'task.law', expected a numeric key" in capsys.readouterr().err
