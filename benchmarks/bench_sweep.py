"""Throughput of ``flexarm sweep`` on a local Dask cluster: 1 worker against 2 workers.

Both are measured in the same run, on the same grid of stable points (the
paper law over ``K_hp`` x ``K_zp``, a short experiment): for each worker count
a :class:`distributed.LocalCluster` of single-threaded worker processes is
started (both clusters live side by side, the idle one costs nothing), every
worker is warmed up (imports, its cached ADAM system, one tiny run), and
:func:`flexarm.control.sweep.run_sweep` is timed from submission to the last
result, into a fresh output folder (nothing reused, no figure), alternating
1 and 2 workers ``--repeat`` times. Cluster start-up is not timed.

Prints points per second for 1 and 2 workers (best of ``--repeat``), the
median ratio of the back-to-back pairs (target >= 1.7 on 2 cores) and the best
over best, the workers' busy share (run time on the workers over workers x
wall time: near 1 when Dask and the driver keep every worker fed) and the load
average: the machine's other users take cores from the second worker. Run with
``python benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
import time
from contextlib import ExitStack

import distributed
import numpy as np

from flexarm.control import Experiment
from flexarm.control.sweep import ModelKey, run_sweep

GRID = {"K_hp": (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9), "K_zp": (2.0, 4.0)}
EXPERIMENT = Experiment(duration=1.5, motion_duration=0.5)


def _warm_up() -> None:
    """Import flexarm, build the cached ADAM pair and run once (on a worker)."""
    from flexarm.control import run_experiment
    from flexarm.control.sweep import cached_system

    run_experiment(cached_system(ModelKey()), "paper", Experiment(duration=0.045))


def _cluster(stack: ExitStack, workers: int):
    cluster = stack.enter_context(
        distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
    )
    client = stack.enter_context(distributed.Client(cluster, set_as_default=False))
    client.wait_for_workers(workers, timeout=120)
    client.run(_warm_up)
    return client


def points_per_second(client, workers: int) -> tuple[float, float]:
    """Throughput of one sweep of the grid on ``client`` [points/s], and the workers' busy share.

    The busy share is the points' run time on the workers over ``workers`` x the sweep's wall
    time: near 1 when the driver keeps every worker fed, whatever cores the machine lends them.
    """
    n_points = len(GRID["K_hp"]) * len(GRID["K_zp"])
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        sweep = run_sweep(
            GRID, out, experiment=EXPERIMENT, client=client, progress=False, plot=False
        )
        wall = time.perf_counter() - start
    assert sweep.computed == n_points
    return n_points / wall, float(sweep.column("wall_time").sum()) / (workers * wall)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=4, help="repetitions (best is kept)")
    args = parser.parse_args(argv)
    n_points = len(GRID["K_hp"]) * len(GRID["K_zp"])
    print(
        f"sweep of {n_points} points (paper law, K_hp = 0.2...0.9 x K_zp = 2, 4, {EXPERIMENT.duration:g} s each), "
        f"best of {max(1, args.repeat)}; load average before: "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    with ExitStack() as stack:
        clients = {n: _cluster(stack, n) for n in (1, 2)}
        # Alternate the two, in pairs measured back to back, so that a change in the machine's
        # load hits both alike; the ratio of each pair cancels the slow drift.
        rates, busy = {1: [], 2: []}, {1: [], 2: []}
        for _ in range(max(1, args.repeat)):
            for n, client in clients.items():
                rate, share = points_per_second(client, n)
                rates[n].append(rate)
                busy[n].append(share)
    one, two = max(rates[1]), max(rates[2])
    pairs = [b / a for a, b in zip(rates[1], rates[2], strict=True)]
    print(f"  1 worker : {one:6.2f} points/s  (runs: {', '.join(f'{r:.2f}' for r in rates[1])})")
    print(f"  2 workers: {two:6.2f} points/s  (runs: {', '.join(f'{r:.2f}' for r in rates[2])})")
    ratio = float(np.median(pairs))
    print(
        f"  2 workers / 1 worker: {ratio:5.2f}x median of back-to-back pairs "
        f"({', '.join(f'{r:.2f}' for r in pairs)}); best/best {two / one:.2f}x "
        f"(target >= 1.7: {'ok' if ratio >= 1.7 else 'MISSED'})"
    )
    print(
        "  workers busy (run time / workers x wall): "
        f"1 worker {np.median(busy[1]):.2f}, 2 workers {np.median(busy[2]):.2f} (median)"
    )
    print("  load average after: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
