"""Time one closed-chain forward-dynamics call of the ADAM pair.

flexarm (``SystemState.update`` + ``forward_dynamics`` with a reused
``KKTSolver``) against ``pin.constraintDynamics`` on the equivalent free-flyer
model (:class:`flexarm.reference.FreeFlyerReference`: only the C++ call is timed,
with ``qf``, ``vf`` and ``tau`` precomputed), in the same run. Each figure is
the median over several rounds of the mean time per call of a round; the
rounds of the two are interleaved so that load changes affect both alike.

Run: ``python benchmarks/bench_forward_dynamics.py [--calls N] [--rounds R]``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import pinocchio as pin
import proxsuite

from flexarm.adam.system import adam_system
from flexarm.dynamics import build_forward_dynamics_kkt, forward_dynamics, hand_wrenches
from flexarm.integrator import project_to_constraint
from flexarm.kkt import KKTSolver
from flexarm.reference import FreeFlyerReference
from flexarm.state import SystemState


def per_call_us(fn, calls: int, rounds: int) -> float:
    """Median over ``rounds`` of the mean wall time of ``fn()`` [us]."""
    return statistics.median(interleaved({"f": fn}, calls, rounds)["f"])


def interleaved(fns: dict, calls: int, rounds: int) -> dict:
    """Per-round mean call times [us] of several functions, rounds interleaved.

    Each round times every function in turn, so a change of machine load hits
    all of them alike; ratios are then taken round by round.
    """
    for fn in fns.values():  # warm-up
        for _ in range(max(calls // 10, 10)):
            fn()
    out = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            out[k].append((time.perf_counter() - t0) / calls * 1e6)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="calls per round")
    parser.add_argument("--rounds", type=int, default=7, help="rounds (median taken)")
    args = parser.parse_args(argv)

    system = adam_system()
    fm = system.fmodel
    rng = np.random.default_rng(0)
    q = system.q0.copy()
    q[fm.theta_idx_v] += 0.05 * rng.standard_normal(fm.n_theta)
    q[fm.e_idx_q] = 2e-3 * rng.standard_normal(fm.n_e)
    state = SystemState(system, q, np.zeros(system.nv))
    project_to_constraint(state)
    q = state.q.copy()
    v = 0.3 * rng.standard_normal(system.nv)
    state.update(q, v)
    project_to_constraint(state)  # v onto A v = 0
    q, v = state.q.copy(), state.v.copy()
    tau = rng.standard_normal(fm.n_theta)

    solver = KKTSolver()
    ref = FreeFlyerReference(system)
    qf, vf = ref.configuration(q, v)
    tau_f = ref.tau(q, v, tau)
    model, data = ref.model, ref.data
    cms, cds, prox = ref.constraint_models, ref.constraint_datas, ref.prox

    # Same answer before timing anything.
    fd = forward_dynamics(state, tau, solver)
    ddq_ref = pin.constraintDynamics(model, data, qf, vf, tau_f, cms, cds, prox)
    err = np.max(np.abs(fd.ddq - ddq_ref[: system.nv])) / np.max(np.abs(ddq_ref))

    def flexarm_call():
        state.update(q, v)
        forward_dynamics(state, tau, solver)

    def flexarm_call_unchecked():
        state.update(q, v, check=False)
        forward_dynamics(state, tau, solver)

    def pinocchio_call():
        pin.constraintDynamics(model, data, qf, vf, tau_f, cms, cds, prox)

    n, r = args.calls, args.rounds
    rounds = interleaved(
        {"pin": pinocchio_call, "flex": flexarm_call, "flex_nc": flexarm_call_unchecked}, n, r
    )
    t_pin, t_flex, t_flex_nc = (statistics.median(rounds[k]) for k in ("pin", "flex", "flex_nc"))
    ratio = statistics.median(f / p for f, p in zip(rounds["flex"], rounds["pin"], strict=True))
    ratio_nc = statistics.median(
        f / p for f, p in zip(rounds["flex_nc"], rounds["pin"], strict=True)
    )

    # Breakdown: the stages of one call (the body of forward_dynamics), each
    # timed in place inside the same loop, so that caches behave as in a real call.
    sel = system.constrained_idx
    stages = ("update", "build KKT", "solve", "wrenches")
    acc_t = dict.fromkeys(stages, 0.0)
    clock = time.perf_counter
    breakdown_calls = n * r
    for _ in range(breakdown_calls):
        t0 = clock()
        state.update(q, v)
        t1 = clock()
        kkt = build_forward_dynamics_kkt(state, tau)
        t2 = clock()
        sol = solver.solve(kkt, check=False)
        t3 = clock()
        f_r = np.zeros(6)
        f_r[sel] = sol.multiplier
        acc = state.J_object @ sol.x + state.bias_object
        hand_wrenches(state, acc, f_r)
        t4 = clock()
        for k, dt in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            acc_t[k] += dt
    breakdown = {k: t / breakdown_calls * 1e6 for k, t in acc_t.items()}
    t_cat = per_call_us(lambda: pin.computeAllTerms(system.model, state.data, q, v), n, r)

    print(
        f"ADAM pair: nq = {system.nq}, nv = {system.nv}, {system.n_constraints} constraint "
        f"rows (rank {fd.rank}); free-flyer model nv = {model.nv}"
    )
    print(
        f"Python {platform.python_version()}, Pinocchio {pin.__version__}, "
        f"ProxSuite {proxsuite.__version__}, NumPy {np.__version__}"
    )
    print(
        f"{n} calls x {r} interleaved rounds; times: median of the per-round means, "
        f"ratios: median of the per-round ratios; relative ddq difference {err:.1e}"
    )
    print(f"  {'pin.constraintDynamics (free-flyer)':46s} {t_pin:8.1f} us")
    print(f"  {'flexarm update + forward_dynamics':46s} {t_flex:8.1f} us")
    print(f"  {'flexarm, update(check=False)':46s} {t_flex_nc:8.1f} us")
    print(f"  {'ratio flexarm / pinocchio':46s} {ratio:8.2f} x  (target <= 2)")
    print(f"  {'ratio, unchecked update':46s} {ratio_nc:8.2f} x")
    print("breakdown of one flexarm call (stages timed in place):")
    labels = {
        "update": "SystemState.update (checked)",
        "build KKT": "build_forward_dynamics_kkt",
        "solve": "KKTSolver.solve (rank reduction + ProxSuite)",
        "wrenches": "object accelerations + hand_wrenches",
    }
    for k, t in breakdown.items():
        print(f"  {labels[k]:46s} {t:8.1f} us")
        if k == "update":
            print(f"  {'  of which pin.computeAllTerms (alone)':46s} {t_cat:8.1f} us")
    print(f"  {'sum of the stages':46s} {sum(breakdown.values()):8.1f} us")


if __name__ == "__main__":
    main()
