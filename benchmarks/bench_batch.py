"""8 sweep points one by one against the batch on all cores (control/sweep/batch.py), in one run.

The points: the paper law over ``K_hp`` on the ``beam2`` ADAM pair, the section-6
experiment (6 s simulated each). Measured in the same run, alternating ``--repeat`` times:

* **one by one**: :func:`~flexarm.control.sweep.runner.run_point` of each point in this
  process, its system already built (this process runs with one BLAS thread, as the
  workers do, so that the rows can be compared bit for bit);
* **batch, warm**: :meth:`~flexarm.control.sweep.batch.BatchPool.run` on a pool of one
  worker per core, started and warmed up before (each worker has built its system: the
  state of a pool after its first batch), as ``bench_sweep.py`` leaves cluster start-up out;
* **batch, cold**: :func:`~flexarm.control.sweep.batch.run_batch` as ``flexarm sweep``
  calls it, in a new Python process (flexarm imported there): the fork server's start
  (importing flexarm) and each worker's build included.

Prints the wall times (best of ``--repeat``), the ratios one by one / batch (target >= 1.7
on 2 cores for the warm batch), whether every row is bit-identical to the one-by-one row,
and the load average at start and end: other users of the machine take cores from the batch.
Run with ``python benchmarks/bench_batch.py``.
"""

from __future__ import annotations

import os

# One BLAS thread here too, before NumPy loads: the rows compared bit for bit (batch.py).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import pickle  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from flexarm.control.sweep import make_point, run_point  # noqa: E402
from flexarm.control.sweep.batch import BatchPool, default_workers  # noqa: E402

K_HP = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _same(rows, reference) -> bool:
    """Every metric of every row equal bit for bit (NaN equal to NaN)."""
    for a, b in zip(rows, reference, strict=True):
        for x, y in zip(a.metrics, b.metrics, strict=True):
            if isinstance(x, float):
                if np.float64(x).tobytes() != np.float64(y).tobytes():
                    return False
            elif x != y:
                return False
    return True


_COLD = """
import os, pickle, sys, time
from flexarm.control.sweep.batch import run_batch
if __name__ == "__main__":
    points = pickle.loads(open(sys.argv[1], "rb").read())
    start = time.perf_counter()
    rows = run_batch(points, int(sys.argv[3]))
    wall = time.perf_counter() - start
    open(sys.argv[2], "wb").write(pickle.dumps((wall, rows)))
"""


def _cold(points, workers: int) -> tuple[float, list]:
    """:func:`run_batch` timed in a new process (its fork server started by that call)."""
    with tempfile.TemporaryDirectory() as tmp:
        src, out, script = (Path(tmp) / n for n in ("points.pkl", "rows.pkl", "cold.py"))
        src.write_bytes(pickle.dumps(points))
        script.write_text(_COLD)
        cmd = [sys.executable, str(script), str(src), str(out), str(workers)]
        subprocess.run(cmd, check=True)
        return pickle.loads(out.read_bytes())


def _timed(run) -> tuple[float, list]:
    start = time.perf_counter()
    rows = run()
    return time.perf_counter() - start, rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="repetitions (best is kept)")
    parser.add_argument("--model", default="beam2", help="link model of the points")
    args = parser.parse_args(argv)
    workers = default_workers()
    points = [make_point({"K_hp": k}, model=args.model) for k in K_HP]
    print(
        f"{len(points)} sweep points (paper law, K_hp = 0.2...0.9, {args.model}, section 6), "
        f"{workers} workers, best of {max(1, args.repeat)}; load average at start: {_load()}"
    )
    run_point(points[0])  # this process's system built, as a worker's
    times = {"one by one": [], "batch, warm": [], "batch, cold": []}
    same, busy = [], []
    with BatchPool(workers) as pool:
        pool.run(points[:workers])  # every worker has built its system
        for _ in range(max(1, args.repeat)):
            t, serial = _timed(lambda: [run_point(p) for p in points])
            times["one by one"].append(t)
            t, rows = _timed(lambda: pool.run(points))
            times["batch, warm"].append(t)
            busy.append(sum(r.wall_time for r in rows) / (workers * t))
            slow = sum(r.wall_time for r in rows) / sum(r.wall_time for r in serial)
            same.append(_same(rows, serial))
            t, rows = _cold(points, workers)
            times["batch, cold"].append(t)
            same.append(_same(rows, serial))
    one = min(times["one by one"])
    for name, ts in times.items():
        best = min(ts)
        runs = ", ".join(f"{x:.2f}" for x in ts)
        print(f"  {name:12s}: {best:6.2f} s  (runs: {runs})  one by one / this: {one / best:4.2f}x")
    warm = one / min(times["batch, warm"])
    print(f"  target >= 1.7x for the warm batch: {'ok' if warm >= 1.7 else 'MISSED'}")
    print(
        f"  warm batch: workers busy {np.median(busy):.2f} of workers x wall; a point runs "
        f"{slow:.2f}x as long on a worker as one by one (the machine's other load)"
    )
    print(f"  rows bit-identical to one by one: {'yes' if all(same) else 'NO'}")
    print(f"  load average at end: {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
