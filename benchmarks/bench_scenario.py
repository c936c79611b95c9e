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
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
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
    finally:
        if saved is None:
            os.environ.pop(LAW_ENV, None)
        else:
            os.environ[LAW_ENV] = saved


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="repetitions (best is kept)")
    parser.add_argument("--laws-only", action="store_true", help="only the compiled-law figures")
    args = parser.parse_args(argv)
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
