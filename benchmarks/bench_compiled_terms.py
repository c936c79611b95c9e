"""The hybrid law with its built-in terms compiled, against the Python law, on the shipped examples.

Issue 29 part 2: the law's terms (gravity compensation, velocity and friction
feed-forward, the K_zi integral: :mod:`flexarm.control.scenario.compiled_terms`) run in
the kernel, so that a run never returns to Python between samples. For each shipped
example whose law is the hybrid law with terms, the same run (the pair built once) with
the compiled law (the default) and with the Python law (``FLEXARM_COMPILED_LAW=0``),
interleaved for ``--repeat`` rounds: the best wall time of each, the real-time factor
(simulated seconds per wall second) and compiled / Python. An example whose law the
kernel does not run (the posture task of a redundant pair, motor-side sensing) says so,
and its two times are the same loop.

Run: ``python benchmarks/bench_compiled_terms.py [--repeat R] [--examples NAME ...]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from flexarm.control import run_experiment
from flexarm.control.config.loader import load_config
from flexarm.control.config.pair import build_pair
from flexarm.control.scenario import compiled_law as compiled_module
from flexarm.kernel_law import LAW_ENV

EXAMPLES = ("ur5_pair", "panda_pair", "xarm7_friction", "ur5_joints")
REPO = Path(__file__).resolve().parents[1]


def _timed(cfg, pair, compiled: bool) -> tuple[float, bool]:
    """One run: (wall time [s], whether the compiled loop ran)."""
    os.environ[LAW_ENV] = "1" if compiled else "0"
    calls = []
    original = compiled_module.run_compiled

    def spy(*args):
        calls.append(1)
        return original(*args)

    compiled_module.run_compiled = spy
    try:
        start = time.perf_counter()
        run_experiment(pair.system, cfg.law, cfg.experiment, servo=pair.servo, kernel="compiled")
        return time.perf_counter() - start, bool(calls)
    finally:
        compiled_module.run_compiled = original


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--examples", nargs="+", default=EXAMPLES, help="shipped example names")
    args = parser.parse_args(argv)
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print(f"{'example':16s} {'compiled':>10s} {'Python':>10s} {'RT comp.':>9s} {'RT Py':>7s}"
          f" {'comp./Py':>9s}  law")  # fmt: skip
    for name in args.examples:
        cfg = load_config(REPO / "examples" / f"{name}.toml")
        pair = build_pair(cfg)
        times = {True: [], False: []}
        ran = False
        for _ in range(args.repeat):
            for compiled in (True, False):
                wall, used = _timed(cfg, pair, compiled)
                times[compiled].append(wall)
                ran |= used and compiled
        t_c, t_p = min(times[True]), min(times[False])
        duration = cfg.experiment.duration
        how = "compiled" if ran else "Python (a term or plant the kernel does not run)"
        print(f"{name:16s} {t_c:9.3f}s {t_p:9.3f}s {duration / t_c:8.1f}x {duration / t_p:6.1f}x"
              f" {t_c / t_p:9.2f}  {how}")  # fmt: skip
    os.environ.pop(LAW_ENV, None)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
