"""The sweep's stability verdict: every channel of the run and the linear loop's radius.

The paper's law has a closed-loop pole at :math:`z = -K_{hp}`, so above 1 its
alternating part grows by :math:`K_{hp}` per sample: the check is the CLI
command of issue 18, ``flexarm sweep --grid K_hp=0.96,0.98,1.02,1.04
--law paper``, on an in-process cluster.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.control import Experiment, run_experiment
from flexarm.control.sweep import point_metrics
from flexarm.control.sweep.linear import loop_spectral_radius
from flexarm.control.sweep.runner import make_point
from flexarm.control.sweep.store import read_sweep_csv
from flexarm.control.sweep.systems import ModelKey, cached_system


@pytest.fixture(scope="module")
def scheduler():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler.address


@pytest.fixture(scope="module")
def khp_rows(scheduler, tmp_path_factory):
    out = tmp_path_factory.mktemp("khp")
    argv = ["sweep", "--grid", "K_hp=0.96,0.98,1.02,1.04", "--law", "paper"]
    assert main([*argv, "--scheduler", scheduler, "--out", str(out), "--quiet"]) == 0
    return {r["K_hp"]: r for r in read_sweep_csv(out / "sweep.csv")}


def test_paper_law_above_1_unstable_by_run_and_by_radius(khp_rows):
    for k_hp, row in khp_rows.items():
        expected = k_hp < 1.0
        assert row["stable"] is expected, row
        assert row["run_stable"] is expected, row  # the 6 s run alone sees it
        assert (row["spectral_radius"] < 1.0) is expected, row


def test_spectral_radius_of_the_paper_law_is_K_hp_above_1(khp_rows):
    """Its pole at z = -K_hp leaves the unit circle first (eigenvalue solver: ~1e-9)."""
    for k_hp in (1.02, 1.04):
        assert khp_rows[k_hp]["spectral_radius"] == pytest.approx(k_hp, rel=1e-6)


def test_the_moment_channel_is_judged(khp_rows):
    """At 1.02 the F_rx oscillation is small; N_rz's alternating part grows (issue 18)."""
    assert "N_rz" in khp_rows[1.02]["reason"]


def test_disagreement_is_said():
    """A run too short to see the divergence: stable by the run, not by the radius."""
    system = cached_system(ModelKey())
    exp = Experiment(duration=0.3, motion_duration=0.3, K_hp=1.02)
    point = make_point({"K_hp": 1.02}, experiment=exp)
    radius = loop_spectral_radius(system, point)
    m = point_metrics(run_experiment(system, "paper", exp), exp, spectral_radius=radius)
    assert m.run_stable and not m.stable
    assert "spectral radius" in m.reason and "looked stable" in m.reason


def test_every_channel_counts():
    """A growing alternation injected in any one channel makes the run unstable."""
    system = cached_system(ModelKey())
    exp = Experiment(duration=2.4, motion_duration=1.0)
    r = run_experiment(system, "paper", exp)
    assert point_metrics(r, exp).run_stable
    grow = (-1.0) ** np.arange(r.t.size) * 1.1 ** (r.t / exp.control_period)
    grow *= 1e-3 / grow[-1]  # 1 mm / 1 mN at the end, tiny before
    for i in range(6):
        h = r.h.copy()
        h[:, 6 + i] += grow * 1e3
        assert not point_metrics(r._replace(h=h), exp).run_stable, i
    d = r.deflections.copy()
    d[:, -1] += grow * 10
    m = point_metrics(r._replace(deflections=d), exp)
    assert not m.run_stable and "deflection" in m.reason
    assert math.isnan(m.spectral_radius)
