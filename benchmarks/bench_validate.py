"""Wall time and peak memory of ``flexarm validate`` at its defaults (issue 30, point 2).

Each measurement is a fresh child process (``python -m flexarm ...``), timed from
the parent; its peak resident memory is the child's ``ru_maxrss``. Measured in
the same run, as baselines: an interpreter that only imports the command
(``flexarm --help``, the fixed cost of any command) and the command with
``--experiment`` (the section-6 experiment with every model, which the default
ran before and now leaves to the option). The goals are the issue's: the
default within 20 s and 1 GB on the 2-core development machine.

Run with ``python benchmarks/bench_validate.py [--no-experiment] [--repeat 2]``
(the ``--experiment`` baseline takes one to two minutes and 1.3 GB).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, resource, subprocess, sys, time
start = time.perf_counter()
out = subprocess.run([sys.executable, "-m", "flexarm", *sys.argv[1:]],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
wall = time.perf_counter() - start
rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
print(json.dumps({"wall": wall, "rss": rss, "status": out.returncode}))
"""
#: The issue's goals for the default.
GOAL_SECONDS = 20.0
GOAL_BYTES = 1 << 30


def measure(args: list[str]) -> dict:
    """``{"wall": s, "rss": bytes, "status": exit status}`` of ``flexarm ARGS`` in a child."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, *args], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _line(name: str, m: dict) -> str:
    return f"{name:34s} {m['wall']:8.1f} s {m['rss'] / 2**20:9.0f} MB   exit {m['status']}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=2, help="runs of the default (default: 2)")
    p.add_argument("--no-experiment", action="store_true", help="skip the --experiment baseline")
    args = p.parse_args(argv)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"load average {load[0]:.2f}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        base = measure(["--help"])
        print(_line("baseline: import only (--help)", base))
        runs = [measure(["validate", "--out", f"{tmp}/v{k}"]) for k in range(args.repeat)]
        for m in runs:
            print(_line("flexarm validate (defaults)", m))
        if not args.no_experiment:
            exp = measure(["validate", "--experiment", "--out", f"{tmp}/e"])
            print(_line("baseline: validate --experiment", exp))
            best = min(m["wall"] for m in runs)
            print(f"default / --experiment: {best / exp['wall']:.2f} x the time")
    best = min(runs, key=lambda m: m["wall"])
    ok = best["wall"] <= GOAL_SECONDS and best["rss"] <= GOAL_BYTES
    print(
        f"default: {best['wall']:.1f} s (goal <= {GOAL_SECONDS:g} s), "
        f"{best['rss'] / 2**20:.0f} MB (goal <= {GOAL_BYTES / 2**20:.0f} MB), "
        f"{best['wall'] - base['wall']:.1f} s beyond the import: {'met' if ok else 'MISSED'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    t0 = time.perf_counter()
    status = main()
    print(f"benchmark took {time.perf_counter() - t0:.0f} s")
    sys.exit(status)
