"""Parameter sweeps on Dask: serial equality, the paper law's steady state, divergence, resume.

The expected values are computed here, independently of the sweep's code:
each point re-run serially with ``run_experiment`` (its last-second means,
peak deflection and closure error taken from the result directly), the paper
law's :math:`K_{hp}/(1+K_{hp})` formula, the lumped spring stiffness
:math:`3EI/l^3`, and run counts taken by wrapping ``run_experiment`` in a
threaded (in-process) cluster. Runs are short (2.5 s with a 1 s motion, or
less) to keep the file fast.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import socket
import time

import distributed
import numpy as np
import pytest

from flexarm import InvalidInputError, SolverError
from flexarm.adam.params import PARAMS
from flexarm.cli import main
from flexarm.control import Experiment, run_experiment
from flexarm.control.sweep import (
    JOURNAL_NAME,
    METRIC_NAMES,
    ModelKey,
    StabilityBounds,
    SweepGrid,
    build_system,
    make_point,
    parse_axis,
    point_metrics,
    read_sweep_csv,
    run_point,
    run_sweep,
)
from flexarm.control.sweep import runner as runner_module
from flexarm.control.sweep import systems as systems_module
from flexarm.control.sweep.driver import connect

EXP = Experiment(duration=2.5, motion_duration=1.0)
K_HP = (0.3, 0.6, 0.9, 1.2)  # 1.2 > 1: the paper law diverges
SHORT = Experiment(duration=0.3, motion_duration=0.3)


def _start(processes: bool, n_workers: int):
    cluster = distributed.LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=processes,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
        death_timeout=60,
    )
    client = distributed.Client(cluster, timeout=60, set_as_default=False)
    return cluster, client


@pytest.fixture(scope="module")
def two_workers():
    """A local cluster of two single-threaded worker processes (shut down after the module)."""
    cluster, client = _start(processes=True, n_workers=2)
    yield client
    client.close(timeout=30)
    cluster.close(timeout=30)


@pytest.fixture(scope="module")
def threaded():
    """One worker thread in this process: wrappers installed here count its runs."""
    cluster, client = _start(processes=False, n_workers=1)
    yield client
    client.close(timeout=30)
    cluster.close(timeout=30)


@pytest.fixture(scope="module")
def pair():
    return build_system(ModelKey())


@pytest.fixture(scope="module")
def khp_sweep(two_workers, tmp_path_factory):
    out = tmp_path_factory.mktemp("khp")
    return run_sweep({"K_hp": K_HP}, out, experiment=EXP, client=two_workers, progress=False)


def _last_second(r, name):
    return r.column(name)[r.t >= r.t[-1] - 1.0 - 1e-9]


# ------------------------------------------------------------ serial equality
def test_two_worker_sweep_equals_serial_run_experiment(khp_sweep, pair):
    assert len(khp_sweep.points) == len(K_HP)
    for p in khp_sweep.points:
        exp = dataclasses.replace(EXP, K_hp=dict(p.point.values)["K_hp"])
        system = pair
        if not p.metrics.stable:
            # The failed run is diagnosed: the gain named with its stable range.
            with pytest.raises(InvalidInputError) as err:
                run_experiment(system, "paper", exp)
            assert err.value.field == "K_hp" and isinstance(err.value.__cause__, SolverError)
            continue
        r = run_experiment(system, "paper", exp)
        m = p.metrics
        assert m.F_rx_last == np.mean(_last_second(r, "F_rx"))
        assert m.N_rz_last == np.mean(_last_second(r, "N_rz"))
        assert m.F_rx_error == m.F_rx_last - exp.internal_force
        assert m.peak_deflection == np.max(np.abs(r.deflections))
        assert m.max_closure_error == np.max(r.closure)
        # Every metric, NaN-aware and bit for bit.
        np.testing.assert_array_equal(
            np.array(point_metrics(r, exp)[:8], float), np.array(m[:8], float)
        )


def test_csv_has_one_row_per_point_with_the_issue_columns(khp_sweep):
    rows = read_sweep_csv(khp_sweep.csv_path)
    assert [r["K_hp"] for r in rows] == list(khp_sweep.column("K_hp"))
    assert list(rows[0]) == [
        "K_hp",
        "law",
        "model",
        "F_rx_last",
        "N_rz_last",
        "F_rx_error",
        "N_rz_error",
        "F_rx_overshoot",
        "F_rx_settling_time",
        "peak_deflection",
        "max_closure_error",
        "stable",
        "reason",
        "spectral_radius",
        "run_stable",
        "wall_time",
    ]
    for row, p in zip(rows, khp_sweep.points, strict=True):
        for name in METRIC_NAMES:
            a, b = row[name], getattr(p.metrics, name)
            assert a == b or (isinstance(b, float) and math.isnan(a) and math.isnan(b)), name
    assert khp_sweep.png_path.is_file() and khp_sweep.png_path.stat().st_size > 10_000


# ------------------------------------------------------ the paper law's statics
def test_paper_law_settles_at_Khp_over_1_plus_Khp_at_every_stable_point(khp_sweep):
    stable = [p for p in khp_sweep.points if p.metrics.stable]
    assert {dict(p.point.values)["K_hp"] for p in stable} == {0.3, 0.6, 0.9}
    for p in stable:
        K_hp = dict(p.point.values)["K_hp"]
        ratio = K_hp / (1.0 + K_hp)
        assert p.metrics.F_rx_last == pytest.approx(ratio * EXP.internal_force, rel=0.03)
        assert p.metrics.N_rz_last == pytest.approx(ratio * EXP.internal_moment, rel=0.03)


def test_diverging_points_are_results_with_a_reason(khp_sweep):
    bad = [p for p in khp_sweep.points if not p.metrics.stable]
    assert {dict(p.point.values)["K_hp"] for p in bad} == {1.2}
    for p in bad:
        # The solver's failure, diagnosed: the gain outside the sampled loop's stable range.
        assert p.metrics.reason.startswith("InvalidInputError: K_hp")
        assert "stable range 0 <= K_hp < 1.000" in p.metrics.reason
        assert "ProxSuite did not solve" in p.metrics.reason
        assert all(math.isnan(x) for x in p.metrics[:8])


def test_integral_law_with_too_high_K_i_is_unstable(two_workers, tmp_path):
    # The sampled limit is 2 (1 - K_hp) / T_s = 80 1/s; 400 1/s is far above it.
    exp = Experiment(duration=1.0, motion_duration=1.0)
    s = run_sweep(
        ["K_i=16,400"], tmp_path, "integral", experiment=exp, client=two_workers, progress=False
    )
    assert list(s.column("stable")) == [True, False]
    assert s.points[1].metrics.reason
    with pytest.raises(InvalidInputError) as err:
        run_experiment(build_system(ModelKey()), "integral", dataclasses.replace(exp, K_i=400.0))
    assert err.value.field == "K_i" and isinstance(err.value.__cause__, SolverError)


def test_a_point_past_its_wall_time_bound_is_stopped(pair, monkeypatch):
    # The Python path takes a few tenths of a second for EXP; the compiled kernel can
    # finish it inside the 0.05 s bound, which made this test depend on the machine.
    monkeypatch.setenv("FLEXARM_KERNEL", "python")
    point = make_point({"K_hp": 0.4}, experiment=EXP, bounds=StabilityBounds(max_wall_time=0.05))
    r = run_point(point)
    monkeypatch.delenv("FLEXARM_KERNEL")
    assert not r.metrics.stable
    assert r.metrics.reason.startswith("time limit")
    # The process's cached system is intact: a normal run afterwards equals a fresh one.
    fresh = run_point(make_point({"K_hp": 0.4}, experiment=SHORT))
    reference = run_experiment(pair, "paper", dataclasses.replace(SHORT, K_hp=0.4))
    assert fresh.metrics.F_rx_last == np.mean(_last_second(reference, "F_rx"))


def test_non_finite_or_growing_runs_are_unstable(pair):
    r = run_experiment(pair, "paper", SHORT)
    assert point_metrics(r, SHORT).stable
    bad = r._replace(closure=np.where(r.t > 0.1, np.nan, r.closure))
    m = point_metrics(bad, SHORT)
    assert not m.stable and m.reason.startswith("non-finite state at t = 0.105")
    bent = r._replace(deflections=r.deflections * 100.0)
    assert "deflection" in point_metrics(bent, SHORT).reason


# ----------------------------------------------------------- models and cache
def test_each_worker_builds_a_system_once_per_model(threaded, tmp_path, monkeypatch):
    built = []

    def counting_build(key):
        built.append(key)
        return build_system(key)

    systems_module.clear_system_cache()
    monkeypatch.setattr(systems_module, "build_system", counting_build)
    grid = {"stiffness_scale": (1.0, 0.5), "K_hp": (0.2, 0.4, 0.6)}
    run_sweep(grid, tmp_path, experiment=SHORT, client=threaded, progress=False, plot=False)
    assert sorted(k.stiffness_scale for k in built) == [0.5, 1.0]
    systems_module.clear_system_cache()


def test_model_parameters_reach_the_system():
    key = ModelKey(object_mass=1.25, stiffness_scale=0.5)
    system = build_system(key)
    assert system.object.mass == 1.25
    fm = system.fmodel
    l3 = PARAMS.value("link3_elastic_length")
    k3 = 3.0 * PARAMS.value("link3_EI") / l3**3
    stiff = sorted(fm.k_e)
    assert stiff[-1] == pytest.approx(0.5 * k3, rel=1e-12)
    default = build_system(ModelKey())
    np.testing.assert_allclose(fm.k_e, 0.5 * default.fmodel.k_e, rtol=1e-12)
    assert default.object.mass == PARAMS.value("object_mass")


def test_link_model_variants_reach_the_system():
    from flexarm.adam.system import adam_system

    paper, beam2 = build_system(ModelKey()), build_system(ModelKey("beam2"))
    # beam2: a deflection and a slope per bending plane, twice paper's coordinates per link.
    assert beam2.nv - paper.nv == paper.fmodel.e_idx_v.size
    point = make_point({"K_hp": 0.4}, model="beam", experiment=SHORT)
    r = run_experiment(adam_system(model="beam"), "paper", point.experiment)
    assert run_point(point).metrics.F_rx_last == np.mean(_last_second(r, "F_rx"))
    assert ModelKey("paper", segments=3).segments == 10  # unused outside "precise"
    assert ModelKey("precise", segments=3).segments == 3
    with pytest.raises(InvalidInputError, match="segments"):
        ModelKey("precise", segments=0)


# ------------------------------------------------------------------- resume
class _Interrupted(Exception):
    pass


def test_an_interrupted_sweep_resumes_without_recomputing(threaded, tmp_path, monkeypatch):
    calls, interrupt_at, active = [], [3], [0]

    def interrupting(system, law, experiment):
        active[0] += 1  # runs in flight on the worker thread (cancelling cannot stop one)
        try:
            return _interrupting(system, law, experiment)
        finally:
            active[0] -= 1

    def _interrupting(system, law, experiment):
        calls.append(experiment.K_hp)
        if len(calls) == interrupt_at[0]:
            # Interrupt only once an earlier point is on disk: how far the other thread
            # got is a matter of timing, and the test needs a partial journal.
            deadline = time.monotonic() + 30.0
            journal = tmp_path / JOURNAL_NAME
            while time.monotonic() < deadline and not (
                journal.exists() and journal.read_text().strip()
            ):
                time.sleep(0.01)
            raise _Interrupted
        return run_experiment(system, law, experiment)

    grid = {"K_hp": (0.1, 0.2, 0.3, 0.4, 0.5)}
    monkeypatch.setattr(runner_module, "run_experiment", interrupting)
    with pytest.raises(_Interrupted):
        run_sweep(grid, tmp_path, experiment=SHORT, client=threaded, progress=False)
    journal = (tmp_path / JOURNAL_NAME).read_text().splitlines()
    first = {json.loads(line)["values"][0][1] for line in journal}
    assert first and len(first) < 5 and first <= set(calls)

    # A task the worker had already started (or taken from its queue before the
    # cancellation reached it) runs on: wait until the scheduler has nothing in
    # flight and the worker has run nothing for 0.3 s before counting the resumed runs.
    deadline, idle_since = time.monotonic() + 30.0, None
    while time.monotonic() < deadline:
        idle = active[0] == 0 and not any(threaded.processing().values())
        now = time.monotonic()
        idle_since = (idle_since or now) if idle else None
        if idle_since is not None and now - idle_since > 0.3:
            break
        time.sleep(0.01)
    calls.clear()
    interrupt_at[0] = None
    s = run_sweep(grid, tmp_path, experiment=SHORT, client=threaded, progress=False)
    assert sorted(calls) == sorted(set(grid["K_hp"]) - first)
    assert (s.computed, s.reused) == (5 - len(first), len(first))
    # Reused and new points alike carry the values of a fresh serial run.
    pair = build_system(ModelKey())
    for p in s.points:
        r = run_experiment(pair, "paper", dataclasses.replace(SHORT, **dict(p.point.values)))
        assert p.metrics.F_rx_last == np.mean(_last_second(r, "F_rx"))

    # A third call computes nothing, even after a torn last line (a write killed half-way).
    with open(tmp_path / JOURNAL_NAME, "a") as fh:
        fh.write('{"id": "torn')
    calls.clear()
    again = run_sweep(grid, tmp_path, experiment=SHORT, client=threaded, progress=False)
    assert calls == [] and again.reused == 5


def test_points_stopped_by_the_time_bound_run_again(threaded, tmp_path, monkeypatch):
    grid = {"K_hp": (0.4,)}
    tight = StabilityBounds(max_wall_time=0.02)
    # The in-process worker runs the Python path here, which cannot finish EXP in 0.02 s.
    monkeypatch.setenv("FLEXARM_KERNEL", "python")
    s = run_sweep(grid, tmp_path, experiment=EXP, bounds=tight, client=threaded, progress=False)
    monkeypatch.delenv("FLEXARM_KERNEL")
    assert s.points[0].metrics.reason.startswith("time limit")
    again = run_sweep(grid, tmp_path, experiment=EXP, client=threaded, progress=False, plot=False)
    assert (again.computed, again.reused) == (1, 0) and again.points[0].metrics.stable


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("K_xx=1,2", "K_xx"),
        ("K_hp", "K_hp"),
        ("K_hp=", "K_hp="),
        ("K_hp=0.1,a", "K_hp=0.1,a"),
        ("K_hp=0:1", "K_hp=0:1"),
        ("K_hp=0:1:x", "K_hp=0:1:x"),
        ("K_hp=0:1:0", "K_hp=0:1:0"),
    ],
)
def test_malformed_grid_axes_are_refused(text, shown):
    with pytest.raises(InvalidInputError, match="grid") as err:
        parse_axis(text)
    assert shown in str(err.value)


def test_range_form_is_linspace():
    assert parse_axis("K_zp=1:4:4").values == (1.0, 2.0, 3.0, 4.0)
    assert parse_axis(" K_hp = 0.4 ").values == (0.4,)


def test_bad_grids_and_values_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(InvalidInputError, match="foo"):
        run_sweep({"foo": [1.0]}, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="at least one axis"):
        run_sweep([], tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="at least one value"):
        SweepGrid.from_mapping({"K_hp": []})
    with pytest.raises(InvalidInputError, match="K_hp"):
        run_sweep({"K_hp": [-0.1]}, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="object_mass"):
        run_sweep({"object_mass": [0.0]}, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="control_period"):
        run_sweep({"control_period": [0.0155]}, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="law"):
        run_sweep({"K_hp": [0.4]}, tmp_path, law="pid", workers=1)
    with pytest.raises(InvalidInputError, match="model"):
        run_sweep({"K_hp": [0.4]}, tmp_path, model="wobbly", workers=1)
    assert not (tmp_path / JOURNAL_NAME).exists()


@pytest.mark.parametrize("workers", [0, -2, 1.5, "2", True])
def test_workers_must_be_a_positive_integer(workers, tmp_path):
    with pytest.raises(InvalidInputError, match="workers"):
        run_sweep({"K_hp": [0.4]}, tmp_path, workers=workers)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_named_after_a_short_timeout(tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(InvalidInputError, match="scheduler") as err:
        connect(address, timeout=1.0)
    assert address in str(err.value) and "1 s" in str(err.value)
    with pytest.raises(InvalidInputError, match=address):
        run_sweep({"K_hp": [0.4]}, tmp_path, scheduler=address, connect_timeout=1.0)


# ---------------------------------------------------------------------- CLI
def test_cli_sweep_on_a_scheduler_writes_csv_and_png(two_workers, tmp_path, capsys):
    out = tmp_path / "cli"
    address = two_workers.scheduler.address
    args = ["sweep", "--grid", "K_hp=0.4,2.0", "--grid", "duration=0.5", "--scheduler", address]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    rows = read_sweep_csv(out / "sweep.csv")
    assert [(r["K_hp"], r["duration"], r["stable"]) for r in rows] == [
        (0.4, 0.5, True),
        (2.0, 0.5, False),
    ]
    assert (out / "sweep.png").is_file()
    assert "2 points (2 run, 0 reused), 1 unstable" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--grid", "K_hp=0.4", "--workers", "0"], "workers: got 0"),
        (["--grid", "K_hp=0.4,x"], "grid: got 'K_hp=0.4,x'"),
        (["--grid", "stiffnes=1"], "grid: got 'stiffnes'"),
        ([], "grid: got ()"),
    ],
)
def test_cli_sweep_bad_input_is_a_flexarm_error(args, message, tmp_path, capsys):
    assert main(["sweep", *args, "--out", str(tmp_path)]) == 2
    assert f"flexarm: error: {message}" in capsys.readouterr().err
