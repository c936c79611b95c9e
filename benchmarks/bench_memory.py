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

Run with ``python benchmarks/bench_memory.py [--segments 10 20 40] [--run]``;
N = 40 needs about 8 GiB free and a minute.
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
    args = parser.parse_args(argv)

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
