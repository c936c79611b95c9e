"""Speed of the compiled step kernel, against baselines measured in the same run.

On the ADAM pair, rounds interleaved so that load changes hit every figure alike
(times: median over rounds; ratios: median of the per-round ratios):

* **kernel step vs pin.constraintDynamics**: one physics step of
  :class:`flexarm.kernel.StepKernel` (Pinocchio passes, springs, servo, KKT
  solve with ProxSuite, integration) against one ``pin.constraintDynamics``
  call with ``pin.ProximalSettings(1e-12, 1e-10, 20)`` on the free-flyer version
  of the pair (:class:`flexarm.reference.FreeFlyerReference`; only the C++ call,
  inputs precomputed), both along the scenario's trajectory (its commands
  replayed; constraintDynamics on its sampled states with their servo torques).
  Target <= 0.6x: the kernel's step does more (springs, servo, integration).
  Also printed: both at a violent random state (velocities of 0.3 rad/s or m/s
  on every coordinate), where the warm-started ProxSuite needs 2-3 iterations
  per step instead of about 1.
* **Python path vs kernel**: :meth:`SemiImplicitEuler.step` against the kernel's step,
  and :meth:`SemiImplicitEuler.advance` in the scenario's periods (inputs held, as
  the Python plant and :meth:`StepKernel.advance` step). Target <= 10x (issue 29), on the
  periods' figure: both sides then time an ``n``-step call, as the Python plant and the
  kernel step; one :meth:`SemiImplicitEuler.step` a call adds its input checks and its
  call's set-up to every step (its verdict is printed too).
  Also printed: the Python reference step, the same step
  built by :meth:`SemiImplicitEuler.step_system` and solved by
  :class:`~flexarm.kkt.SchurKKTSolver` (how the Python path stepped before
  :mod:`flexarm.python_step`).
* **tree step vs the earlier step**: the default ``step_solver="tree"`` against
  ``step_solver="proxsuite"`` (dense M, ProxSuite's QP), same state and inputs.
* **scenario real-time factor**: the 6 s section-6 experiment
  (:func:`flexarm.control.run_experiment`, paper law, kernel) in simulated
  seconds per wall second. Target >= 150 (issue 29; an earlier issue's was 50).
* **scenario vs bare kernel loop**: the same scenario against the kernel alone
  advancing the same periods with the scenario's own servo commands (replayed,
  so that both do the same physics work). Target <= 1.3x (the controller no
  longer dominates; with the law compiled in the kernel, issue 29 part 2).

Run: ``python benchmarks/bench_kernel.py [--rounds R]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.control.scenario.servo import VelocityServo
from flexarm.integrator import SemiImplicitEuler, project_to_constraint
from flexarm.kkt import SchurKKTSolver
from flexarm.reference import FreeFlyerReference
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium
from flexarm.step_io import check_step_inputs


def rounds_of(fns: dict, rounds: int) -> dict:
    """Per-round results of several timers ``fn() -> seconds per unit``, interleaved."""
    for fn in fns.values():  # warm-up
        fn()
    out = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            out[k].append(fn())
    return out


def ratio(rounds: dict, a: str, b: str) -> float:
    return statistics.median(x / y for x, y in zip(rounds[a], rounds[b], strict=True))


def verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (median)")
    parser.add_argument("--steps", type=int, default=2000, help="steps per round of a step timer")
    args = parser.parse_args(argv)
    if not fk.AVAILABLE:
        print(f"the compiled kernel is unavailable: {fk.UNAVAILABLE_REASON}")
        return 1

    system = adam_system()
    fm = system.fmodel
    exp = Experiment()
    dt = exp.physics_step
    gain = VelocityServo.adam().gain
    rng = np.random.default_rng(0)

    # A moving state on the constraint, and a held servo command.
    q = system.q0.copy()
    q[fm.theta_idx_v] += 0.05 * rng.standard_normal(fm.n_theta)
    q[fm.e_idx_q] += 2e-3 * rng.standard_normal(fm.n_e)
    state = SystemState(system, q, 0.3 * rng.standard_normal(system.nv))
    project_to_constraint(state)
    q, v = state.q.copy(), state.v.copy()
    command = 0.05 * rng.standard_normal(fm.n_theta)
    tau = gain * (command - v[fm.theta_idx_v])

    ref = FreeFlyerReference(system)
    prox = pin.ProximalSettings(1e-12, 1e-10, 20)
    qf, vf = ref.configuration(q, v)
    tau_f = ref.tau(q, v, tau)
    cms, cds = ref.constraint_models, ref.constraint_datas
    n = args.steps

    kern = fk.StepKernel(system, dt, exp.baumgarte_beta)
    earlier = fk.StepKernel(system, dt, exp.baumgarte_beta, step_solver="proxsuite")
    integ = SemiImplicitEuler(system, dt, exp.baumgarte_beta)
    py_state = SystemState(system, q, v)

    def pinocchio_call():
        t0 = time.perf_counter()
        for _ in range(n):
            pin.constraintDynamics(ref.model, ref.data, qf, vf, tau_f, cms, cds, prox)
        return (time.perf_counter() - t0) / n

    def kernel_step():
        kern.set_state(q, v)
        t0 = time.perf_counter()
        kern.advance(n, None, gain, command)
        return (time.perf_counter() - t0) / n

    def earlier_step():
        earlier.set_state(q, v)
        t0 = time.perf_counter()
        earlier.advance(n, None, gain, command)
        return (time.perf_counter() - t0) / n

    def python_step():
        py_state.update(q, v)
        m = max(n // 10, 50)
        t0 = time.perf_counter()
        for _ in range(m):
            integ.step(py_state, servo_gain=gain, velocity_command=command)
        return (time.perf_counter() - t0) / m

    def python_step_unchecked():
        """As the Python plant steps: inputs validated once per sample, not per step."""
        py_state.update(q, v)
        m = max(n // 10, 50)
        t0 = time.perf_counter()
        for _ in range(m):
            integ.step(py_state, servo_gain=gain, velocity_command=command, check=False)
        return (time.perf_counter() - t0) / m

    def python_period():
        """As the Python plant steps: periods of the scenario's n_sub steps with the inputs
        held, validated once a period (SemiImplicitEuler.advance, as StepKernel.advance)."""
        py_state.update(q, v)
        periods = max(n // 10 // n_sub, 4)
        t0 = time.perf_counter()
        for _ in range(periods):
            integ.advance(py_state, n_sub, None, gain, command)
        return (time.perf_counter() - t0) / (periods * n_sub)

    schur = SchurKKTSolver(residuals=False)

    def reference_step():
        """The readable build-then-solve step: step_system, SchurKKTSolver, integrate."""
        py_state.update(q, v)
        m = max(n // 10, 50)
        t0 = time.perf_counter()
        for _ in range(m):
            t, g, c = check_step_inputs(system, py_state, None, gain, command)
            dv = schur.solve(integ.step_system(py_state, t, g, c), check=False).x
            v_next = py_state.v + dv
            py_state.update(pin.integrate(system.model, py_state.q, v_next * dt), v_next, False)
        return (time.perf_counter() - t0) / m

    n_periods = round(exp.duration / exp.control_period)
    n_sub = exp.steps_per_sample()
    q0 = closed_chain_equilibrium(system).q
    bare = fk.StepKernel(system, dt, exp.baumgarte_beta)
    commands = run_experiment(system, "paper", exp, kernel="compiled").command[:n_periods]
    # The scenario's sampled states, for constraintDynamics on the same trajectory.
    th = fm.theta_idx_v
    bare.set_state(q0, np.zeros(system.nv))
    along = []
    for cmd in commands:
        qs, vs = bare.q, bare.v
        qf_s, vf_s = ref.configuration(qs, vs)
        along.append((qf_s, vf_s, ref.tau(qs, vs, gain * (cmd - vs[th]))))
        bare.advance(n_sub, None, gain, cmd)
    n_total = n_periods * n_sub

    def pinocchio_along():
        t0 = time.perf_counter()
        for qf_s, vf_s, tau_s in along:
            for _ in range(n_sub):
                pin.constraintDynamics(ref.model, ref.data, qf_s, vf_s, tau_s, cms, cds, prox)
        return (time.perf_counter() - t0) / n_total

    def scenario():
        t0 = time.perf_counter()
        run_experiment(system, "paper", exp, kernel="compiled")
        return time.perf_counter() - t0

    def bare_loop():
        bare.set_state(q0, np.zeros(system.nv))
        t0 = time.perf_counter()
        for cmd in commands:
            bare.advance(n_sub, None, gain, cmd)
        return time.perf_counter() - t0

    load0 = os.getloadavg()
    steps = rounds_of(
        {
            "pin": pinocchio_call,
            "kernel": kernel_step,
            "earlier": earlier_step,
            "python": python_step,
            "python_unchecked": python_step_unchecked,
            "python_period": python_period,
            "reference": reference_step,
        },
        args.rounds,
    )
    scen = rounds_of(
        {"scenario": scenario, "bare": bare_loop, "pin_along": pinocchio_along}, args.rounds
    )
    scen["kernel_along"] = [t / n_total for t in scen["bare"]]

    t_pin, t_k, t_e, t_py, t_pyu, t_ref = (
        statistics.median(steps[k]) * 1e6
        for k in ("pin", "kernel", "earlier", "python", "python_unchecked", "reference")
    )
    r_e = ratio(steps, "kernel", "earlier")
    t_pin_a, t_k_a = (statistics.median(scen[k]) * 1e6 for k in ("pin_along", "kernel_along"))
    r_pin = ratio(scen, "kernel_along", "pin_along")
    r_pin_random = ratio(steps, "kernel", "pin")
    r_py = ratio(steps, "python", "kernel")
    r_ref = ratio(steps, "reference", "kernel")
    r_pyu = ratio(steps, "python_unchecked", "kernel")
    r_py_ref = ratio(steps, "python", "reference")
    t_pyp = statistics.median(steps["python_period"]) * 1e6
    r_pyp = ratio(steps, "python_period", "kernel")
    t_s, t_b = (statistics.median(scen[k]) for k in ("scenario", "bare"))
    rtf = exp.duration / t_s
    r_s = ratio(scen, "scenario", "bare")

    load = os.getloadavg()
    print(
        f"ADAM pair, nv = {system.nv}; Python {platform.python_version()}, Pinocchio "
        f"{pin.__version__}; kernel built with {fk._ext.COMPILER}, ProxSuite "
        f"{fk._ext.PROXSUITE_VERSION}"
    )
    print(
        f"load average (1, 5, 15 min) {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} at the start, "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end, on {os.cpu_count()} cores"
    )
    print(f"{args.rounds} interleaved rounds; times: medians, ratios: medians of per-round ratios")
    print("along the scenario's trajectory (commands replayed):")
    print(f"  {'pin.constraintDynamics, free-flyer, prox(1e-12, 1e-10, 20)':62s} {t_pin_a:8.1f} us")
    print(f"  {'kernel physics step (StepKernel.advance)':62s} {t_k_a:8.1f} us")
    print(
        f"  {'kernel step / constraintDynamics':62s} {r_pin:8.2f} x (<= 0.6: {verdict(r_pin <= 0.6)})"
    )
    print("at a violent random state (same state for all three):")
    print(f"  {'pin.constraintDynamics, free-flyer, prox(1e-12, 1e-10, 20)':62s} {t_pin:8.1f} us")
    print(f"  {'kernel physics step':62s} {t_k:8.1f} us")
    print(f"  {'the earlier kernel step (step_solver=proxsuite)':62s} {t_e:8.1f} us")
    print(f"  {'Python path step (SemiImplicitEuler.step)':62s} {t_py:8.1f} us")
    print(f"  {'kernel step / constraintDynamics':62s} {r_pin_random:8.2f} x")
    print(f"  {'kernel step / the earlier kernel step':62s} {r_e:8.2f} x")
    print(f"  {'Python path step, inputs checked once (check=False)':62s} {t_pyu:8.1f} us")
    print(f"  {'Python reference step (step_system + SchurKKTSolver)':62s} {t_ref:8.1f} us")
    print(f"  {'Python path / kernel':62s} {r_py:8.1f} x (<= 10: {verdict(r_py <= 10)})")
    print(f"  {'Python path, check=False / kernel':62s} {r_pyu:8.1f} x")
    print(
        f"  {f'Python path step in periods of {n_sub} (SemiImplicitEuler.advance)':62s} {t_pyp:8.1f} us"
    )
    print(
        f"  {'Python path, periods / kernel (StepKernel.advance)':62s} {r_pyp:8.1f} x "
        f"(<= 10: {verdict(r_pyp <= 10)})"
    )
    print(f"  {'Python reference step / kernel':62s} {r_ref:8.1f} x")
    print(f"  {'Python path / Python reference step':62s} {r_py_ref:8.2f} x")
    print(
        f"  {f'scenario, {exp.duration:g} s (run_experiment, paper law, kernel)':62s} {t_s:8.3f} s"
    )
    print(f"  {f'bare kernel loop, {n_periods} periods of {n_sub} steps':62s} {t_b:8.3f} s")
    print(f"  {'scenario real-time factor':62s} {rtf:8.1f} x (>= 150: {verdict(rtf >= 150)})")
    print(f"  {'scenario / bare kernel loop':62s} {r_s:8.2f} x (<= 1.3: {verdict(r_s <= 1.3)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
