"""Speed of the section-6 scenario against a bare Pinocchio closed-chain loop.

Both are measured in the same run, on the same machine, at the same 1 ms step
for the same number of steps:

* **scenario**: :func:`flexarm.control.run_experiment` (paper law) on the ADAM
  default: the hybrid controller at 15 ms, the closed-chain KKT solve for the
  wrist sensors at each sample, and the semi-implicit Euler step with the
  velocity servos at 1 ms.
* **bare loop**: the equivalent free-flyer model of
  :class:`flexarm.reference.FreeFlyerReference` (the object a free-flyer body
  welded to both hands by ``pin.RigidConstraintModel``), stepped by
  ``pin.constraintDynamics`` with zero joint torques plus the spring forces,
  semi-explicit Euler ``v += dt a; q = pin.integrate(model, q, v dt)``.

Prints both wall times (best of ``--repeat``), the scenario's real-time factor
(simulated seconds per wall second, target >= 10) and the ratio
scenario / bare loop (target <= 3).

**The law compiled** (issue 29 part 2): with each law (``paper``, ``integral``) the
section-6 run on the kernel with the hybrid law compiled in it
(:mod:`flexarm.control.scenario.compiled_law`, the default) and with the Python
law (``FLEXARM_COMPILED_LAW=0``), interleaved in the same run: both real-time
factors (target >= 150 with the compiled law), their ratio, and the load average
at start and end. Run with ``python benchmarks/bench_scenario.py``.

**Against another checkout** (``--baseline DIR``, e.g. a ``git worktree`` of the
commit before a change, its kernel compiled in place): the compiled-law run of this
checkout (with the default wrist-sensor solve and with ``FLEXARM_SENSOR_SOLVER=tree``)
and of ``DIR``, each in a worker process of its own (the same interpreter, ``flexarm``
imported from its checkout), timed in alternating rounds: the real-time factors per
law and their ratios to the baseline, with the load.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

if __name__ == "__main__" and "--worker" in sys.argv:  # import flexarm from the given checkout
    _root = Path(sys.argv[sys.argv.index("--worker") + 1]).resolve()
    sys.path.insert(0, str(_root))
    import flexarm  # noqa: F401  (the checkout's, before its control package is mapped)

    _spec = importlib.util.spec_from_file_location(
        "flexarm.control", _root / "control" / "__init__.py",
        submodule_search_locations=[str(_root / "control")],
    )  # fmt: skip
    _control = importlib.util.module_from_spec(_spec)
    sys.modules["flexarm.control"] = _control
    _spec.loader.exec_module(_control)

import pinocchio as pin

from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.kernel_law import LAW_ENV
from flexarm.reference import FreeFlyerReference
from flexarm.statics import closed_chain_equilibrium


def bare_loop(ref: FreeFlyerReference, q_arm, n_steps: int, dt: float) -> tuple[float, float]:
    """``n_steps`` of constraintDynamics + integrate; returns (wall time [s], closure drift [m])."""
    model, data = ref.model, ref.data
    q, v = ref.configuration(q_arm, np.zeros(ref.n_arm_v))
    nq, nv = ref.n_arm_q, ref.n_arm_v
    zeros_theta = np.zeros(ref.fmodel.n_theta)
    pin.initConstraintDynamics(model, data, ref.constraint_models, ref.constraint_datas)
    start = time.perf_counter()
    for _ in range(n_steps):
        tau = ref.tau(q[:nq], v[:nv], zeros_theta)
        a = pin.constraintDynamics(
            model, data, q, v, tau, ref.constraint_models, ref.constraint_datas, ref.prox
        )
        v = v + dt * a
        q = pin.integrate(model, q, v * dt)
    wall = time.perf_counter() - start
    if not np.all(np.isfinite(q)):
        return wall, float("nan")
    pin.framesForwardKinematics(model, data, q)
    drift = 0.0
    for cm in ref.constraint_models:
        T1 = data.oMi[cm.joint1_id] * cm.joint1_placement
        T2 = data.oMi[cm.joint2_id] * cm.joint2_placement
        drift = max(drift, float(np.linalg.norm(T1.translation - T2.translation)))
    return wall, drift


def law_paths(system, exp: Experiment, repeat: int) -> None:
    """Section-6 real-time factor per law, compiled law vs Python law, interleaved."""
    print(f"section 6 on the kernel, compiled law vs Python law (best of {repeat}):")
    saved = os.environ.get(LAW_ENV)
    try:
        for law in ("paper", "integral"):
            best = {}
            for _ in range(repeat):
                for name, value in (("compiled", "1"), ("python", "0")):
                    os.environ[LAW_ENV] = value
                    t0 = time.perf_counter()
                    run_experiment(system, law, exp, kernel="compiled")
                    wall = time.perf_counter() - t0
                    best[name] = min(best.get(name, np.inf), wall)
            rtf_c, rtf_p = exp.duration / best["compiled"], exp.duration / best["python"]
            verdict = "ok" if rtf_c >= 150 else "MISSED"
            print(
                f"  {law:8s} compiled {best['compiled'] * 1e3:7.1f} ms ({rtf_c:6.1f}x real time, "
                f"target >= 150: {verdict}), Python law {best['python'] * 1e3:7.1f} ms "
                f"({rtf_p:6.1f}x): compiled / Python = {best['compiled'] / best['python']:.2f}"
            )
            os.environ[LAW_ENV] = "1"
            python_part(system, law, exp, repeat)
    finally:
        if saved is None:
            os.environ.pop(LAW_ENV, None)
        else:
            os.environ[LAW_ENV] = saved


def _timed_run(system, law: str, exp: Experiment) -> tuple[float, float]:
    """One compiled-law run: its wall time and that of its one C++ call ``run_hybrid`` [s]."""
    from flexarm import kernel_law

    run, inside = kernel_law.CompiledHybridLaw.run, [0.0]

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return run(self, *args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t0

    kernel_law.CompiledHybridLaw.run = timed
    try:
        t0 = time.perf_counter()
        run_experiment(system, law, exp, kernel="compiled")
        return time.perf_counter() - t0, inside[0]
    finally:
        kernel_law.CompiledHybridLaw.run = run


def python_part(system, law: str, exp: Experiment, repeat: int) -> None:
    """The compiled-law run's Python part: ``run_experiment`` minus ``run_hybrid`` (best of)."""
    parts = [_timed_run(system, law, exp) for _ in range(repeat)]
    best = min(wall - cxx for wall, cxx in parts)
    cxx = min(c for _, c in parts)
    print(f"  {law:8s} compiled: Python around run_hybrid {best * 1e3:5.2f} ms, run_hybrid "
          f"{cxx * 1e3:5.1f} ms (best of {repeat})")  # fmt: skip


def worker() -> int:
    """Serve timings: each line of stdin names a law; answers the wall time [s] of its run."""
    system, exp = adam_system(), Experiment()
    run_experiment(system, "paper", Experiment(duration=0.15))  # warm-up (imports, caches)
    print(f"ready {Path(sys.modules['flexarm'].__file__).parent.parent}", flush=True)
    for line in sys.stdin:
        wall, cxx = _timed_run(system, line.strip(), exp)
        print(f"{wall!r} {cxx!r}", flush=True)
    return 0


def _start_worker(root: Path, env: dict | None = None) -> subprocess.Popen:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(root)]
    env = {**os.environ, **(env or {})}
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    ready = proc.stdout.readline().split()
    if ready[:1] != ["ready"] or Path(ready[1]) != root:
        proc.kill()
        raise SystemExit(f"the worker for {root} imported flexarm from {ready[1:]}")
    return proc


def _time(proc: subprocess.Popen, law: str) -> tuple[float, float]:
    """A worker's run of ``law``: its wall time and its Python part (without ``run_hybrid``) [s]."""
    proc.stdin.write(law + "\n")
    proc.stdin.flush()
    wall, cxx = (float(x) for x in proc.stdout.readline().split())
    return wall, wall - cxx


def against_baseline(baseline: Path, repeat: int, duration: float) -> None:
    """The compiled-law run of this checkout against ``baseline``'s, alternating rounds."""
    from flexarm.kernel import SENSOR_ENV  # this checkout's (the baseline may not have it)

    here = Path(__file__).resolve().parent.parent
    load0 = os.getloadavg()[0]
    procs = {
        "this": _start_worker(here, {SENSOR_ENV: "proxsuite"}),
        "this, tree sensors": _start_worker(here, {SENSOR_ENV: "tree"}),
        "baseline": _start_worker(baseline.resolve()),
    }
    print(f"section 6, compiled law, this checkout against {baseline} (best of {repeat}):")
    try:
        for law in ("paper", "integral"):
            best = {name: np.inf for name in procs}
            python = dict(best)
            for _ in range(repeat):
                for name, proc in procs.items():
                    wall, part = _time(proc, law)
                    best[name], python[name] = min(best[name], wall), min(python[name], part)
            for name, t in best.items():
                rtf = duration / t
                verdict = "ok" if rtf >= 150 else "MISSED"
                print(
                    f"  {law:8s} {name:18s} {t * 1e3:6.1f} ms ({rtf:6.1f}x real time, target "
                    f">= 150: {verdict}): / baseline = {t / best['baseline']:.2f}; Python "
                    f"around run_hybrid {python[name] * 1e3:5.2f} ms"
                )
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    print(f"  load average at start {load0:.2f}, at end {os.getloadavg()[0]:.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="repetitions (best is kept)")
    parser.add_argument("--laws-only", action="store_true", help="only the compiled-law figures")
    parser.add_argument(
        "--baseline", type=Path, help="a flexarm checkout (kernel built in place) to time against"
    )
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker is not None:
        return worker()
    if args.baseline is not None:
        against_baseline(args.baseline, max(1, args.repeat), Experiment().duration)
        return 0
    load0 = os.getloadavg()

    system = adam_system()
    exp = Experiment()
    n_steps = round(exp.duration / exp.physics_step)
    ref = FreeFlyerReference(system)
    q_arm = closed_chain_equilibrium(system).q

    run_experiment(system, "paper", Experiment(duration=0.15))  # warm-up (imports, caches)
    law_paths(system, exp, max(1, args.repeat))
    if args.laws_only:
        print(f"  load average at start {load0[0]:.2f}, at end {os.getloadavg()[0]:.2f}")
        return 0
    bare_loop(ref, q_arm, 100, exp.physics_step)

    t_scen, t_bare = [], []
    drift = float("nan")
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        run_experiment(system, "paper", exp)
        t_scen.append(time.perf_counter() - t0)
        wall, drift = bare_loop(ref, q_arm, n_steps, exp.physics_step)
        t_bare.append(wall)
    best_s, best_b = min(t_scen), min(t_bare)
    rtf = exp.duration / best_s
    ratio = best_s / best_b
    print(
        f"ADAM pair, {exp.duration:g} s simulated, {n_steps} steps of "
        f"{exp.physics_step * 1e3:g} ms (best of {len(t_scen)})"
    )
    print(f"  scenario (run_experiment, paper law): {best_s:8.3f} s wall")
    print(f"  bare loop (constraintDynamics + integrate, free-flyer object): {best_b:8.3f} s wall")
    print(f"    bare loop closure drift after {exp.duration:g} s: {drift:.2e} m")
    print(
        f"  scenario real-time factor: {rtf:6.1f} simulated s / wall s "
        f"(target >= 10: {'ok' if rtf >= 10 else 'MISSED'})"
    )
    print(
        f"  scenario / bare loop:      {ratio:6.2f}x "
        f"(target <= 3: {'ok' if ratio <= 3 else 'MISSED'})"
    )
    print(f"  load average at start {load0[0]:.2f}, at end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
