"""Peak memory of the ``precise`` ADAM pair against flexarm's estimate (issue 18).

For each segment count N, a fresh child process builds
``adam_system(model="precise", segments=N)`` (and, with ``--run``, runs 0.03 s
of the scenario on it) and reports its peak resident memory (``ru_maxrss``);
the parent prints it next to the baseline, an interpreter that imported the
same modules and built nothing, and next to :mod:`flexarm.sizes`' estimate.
The refusal check is lifted in the child (``available_memory`` patched) so
that the measurement is not refused; the last line gives the largest N the
check lets through on this machine (3 Pinocchio data objects of 64 nv^3
bytes each, plus 0.2 GiB).

With ``--lengths`` (issue 29) it checks instead that a run's memory does not
grow with its length beyond its record: a fresh child runs the section-6
scenario on the ADAM pair for each duration (default 10 s and 100 s, the
compiled path; ``--python`` the Python path) under :mod:`tracemalloc` and
reports the peak of the Python allocations and the peak resident memory,
against a child that built the same system and ran nothing, and against
:func:`flexarm.sizes.run_bytes`, the record's size. What grows between the two
lengths must be the record (ratio to ``run_bytes`` of the extra samples at
most 1; the kernel allocates nothing per step).

Run with ``python benchmarks/bench_memory.py [--segments 10 20 40] [--run]``;
N = 40 needs about 8 GiB free and a minute. ``python benchmarks/bench_memory.py
--lengths [10 100] [--python]``: a minute on the compiled path.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys
import flexarm.sizes as sizes
from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
n, run = int(sys.argv[1]), sys.argv[2] == "1"
if n > 0:
    sizes.available_memory = lambda: None  # measure, do not refuse
    system = adam_system(model="precise", segments=n)
    nv, nj = system.nv, system.model.njoints
    if run:
        run_experiment(system, "paper", Experiment(duration=0.03, motion_duration=0.03))
else:
    nv = nj = 0
print(json.dumps({"nv": nv, "njoints": nj,
                  "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


LENGTH_CHILD = r"""
import json, resource, sys, tracemalloc
from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
duration, path = float(sys.argv[1]), sys.argv[2]
system = adam_system()
tracemalloc.start()
base = tracemalloc.get_traced_memory()[0]
if duration > 0:
    result = run_experiment(system, "paper", Experiment(duration=duration), kernel=path)
    samples = len(result.t)
else:
    samples = 0
current, peak = tracemalloc.get_traced_memory()
print(json.dumps({"samples": samples, "nq": system.nq, "n_theta": system.fmodel.n_theta,
                  "peak": peak - base, "kept": current - base,
                  "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


def _measure_length(duration: float, path: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", LENGTH_CHILD, str(duration), path],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def lengths(durations: list[float], path: str) -> int:
    """Peak memory of runs of each duration against the record's size (module docstring)."""
    import os

    from flexarm.sizes import format_bytes, run_bytes

    load0 = os.getloadavg()[0]
    base = _measure_length(0.0, path)
    runs = [_measure_length(d, path) for d in durations]
    print(f"the section-6 scenario on the ADAM pair, {path} path; load {load0:.2f} -> "
          f"{os.getloadavg()[0]:.2f}; baseline: the system built, nothing run: "
          f"peak RSS {format_bytes(base['rss'])}")  # fmt: skip
    print(f"{'duration':>9s} {'samples':>8s} {'traced peak':>12s} {'kept':>10s} "
          f"{'RSS - base':>11s} {'run_bytes':>10s}")  # fmt: skip
    for d, m in zip(durations, runs, strict=True):
        rb = run_bytes(m["samples"], m["nq"], m["n_theta"])
        print(f"{d:8.0f}s {m['samples']:8d} {format_bytes(m['peak']):>12s} "
              f"{format_bytes(m['kept']):>10s} {format_bytes(m['rss'] - base['rss']):>11s} "
              f"{format_bytes(rb):>10s}")  # fmt: skip
    first, last = runs[0], runs[-1]
    extra = run_bytes(last["samples"] - first["samples"], last["nq"], last["n_theta"])
    grown = last["peak"] - first["peak"]
    print(f"growth of the traced peak {format_bytes(grown)} for "
          f"{last['samples'] - first['samples']} more samples: {grown / extra:.2f} x run_bytes "
          f"of those samples (<= 1: {'ok' if grown <= extra else 'MISSED'})")  # fmt: skip
    return 0


def _measure(n: int, run: bool) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), "1" if run else "0"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    from flexarm.sizes import (
        DATA_PER_RUN,
        available_memory,
        data_bytes,
        format_bytes,
        link_coordinates,
        model_bytes,
    )

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, nargs="+", default=[10, 20, 40])
    parser.add_argument("--run", action="store_true", help="also run 0.03 s of the scenario")
    parser.add_argument(
        "--lengths", type=float, nargs="*", help="durations [s] of runs (default 10 100)"
    )
    parser.add_argument("--python", action="store_true", help="--lengths on the Python path")
    args = parser.parse_args(argv)
    if args.lengths is not None:
        return lengths(args.lengths or [10.0, 100.0], "python" if args.python else "compiled")

    base = _measure(0, False)["rss"]
    print(f"baseline (imports only): {format_bytes(base)}")
    print(f"{'N':>4s} {'nv':>5s} {'peak RSS':>11s} {'above base':>11s} "
          f"{'one Data est.':>14s} {'ratio':>6s}")  # fmt: skip
    for n in args.segments:
        m = _measure(n, args.run)
        extra = m["rss"] - base
        one = data_bytes(m["nv"], m["njoints"])
        print(
            f"{n:4d} {m['nv']:5d} {format_bytes(m['rss']):>11s} {format_bytes(extra):>11s} "
            f"{format_bytes(one):>14s} {extra / one:6.2f}"
        )
    free = available_memory()
    if free is None:
        print("available memory unknown: the refusal check passes everything")
        return 0
    n = 1
    while model_bytes(6 + 4 * link_coordinates("precise", n + 1)) <= free:
        n += 1
    print(
        f"available {format_bytes(free)}: the check refuses the precise pair above N = {n} "
        f"({DATA_PER_RUN} data objects of 64 nv^3 bytes, nv = {6 + 4 * link_coordinates('precise', n)})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
