"""Cost of a control sample with the QP law against the pseudo-inverse law, in the same run.

Measured on the same machine, in the same process, on the same recorded inputs:

* **per sample**: the law alone (:meth:`command` on the :class:`ControlSample`
  of every sample of a run): the pseudo-inverse hybrid law
  (:class:`~flexarm.control.laws.hybrid.SymmetricHybridController`) and the QP law
  (:class:`~flexarm.control.laws.qp_law.QPHybridController`, one warm-started
  ProxSuite QP per sample), on the limit scenario ``examples/panda_limits.toml``
  (14 joints; as shipped, with the inertia feed-forward and the plan re-timing of
  its ``[qp]`` table; without the re-timing; without either: their costs in the
  same run) and on the ADAM section-6 scenario;
* **whole run**: ``run_experiment`` of the ADAM section-6 scenario with each law,
  its real-time factor (simulated seconds per wall second; target for the QP
  law: at least 50) and the ratio QP / pseudo-inverse.

* **every shipped example** (``examples/*.toml`` and the ADAM default): the law of its
  configuration per sample, timed in its own closed-loop run, as a fraction of its control
  period (mean and 99th percentile; target: at most 10 %); the limit scenario's also with the re-timing's reference look-ahead (the law's SVD
  at every step of every sample, :attr:`~flexarm.control.laws.retiming.PlanRetimer.lookahead`
  ``"svd"``, ``refresh`` 1), the baseline of the same run;
* **the limit scenario's whole run**: ``run_experiment`` of ``examples/panda_limits.toml``
  once the pair is built, QP law and re-timing, its real-time factor with the QP law
  compiled in the kernel (:mod:`flexarm.control.scenario.compiled_qp`, the default), with
  the Python law (``FLEXARM_COMPILED_LAW=0``) and with the reference look-ahead, interleaved
  (target: at least 10x);
* **the compiled QP law per sample**: on the examples that use the QP law, the compiled
  law's own time per sample (timed inside the kernel, ``CompiledQPLaw.law_seconds``)
  against the Python law's in the same run of this script.

Prints the best of ``--repeat`` for each, and the load average at start and end. Run with
``python benchmarks/bench_controller.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.control.config.pair import build_pair, config_controller
from flexarm.control.config.qp_table import qp_factory
from flexarm.control.laws.interface import ControlLaw
from flexarm.control.scenario.servo import VelocityServo
from flexarm.kernel_law import LAW_ENV

REPO = Path(__file__).resolve().parents[1]


class Recorder(ControlLaw):
    """Wraps a law and keeps every sample it is given (to replay them)."""

    def __init__(self, law):
        self.law = law
        self.control_period = law.control_period
        self.needs_state = True
        self.samples = []

    def sample_torque(self, state):
        return self.law.sample_torque(state)

    def plan(self, trajectory):
        self.trajectory = trajectory  # the run's plan, for a law that re-times it

    def command(self, sample):
        if sample.k >= 0:
            self.samples.append(sample)
        return self.law.command(sample)


def replay(law, samples, repeat: int, trajectory=None) -> float:
    """Best wall time per sample [s] of ``law.command`` over the recorded samples."""
    best = np.inf
    for _ in range(repeat):
        law.reset()
        if trajectory is not None and callable(getattr(law, "plan", None)):
            law.plan(trajectory)
        start = time.perf_counter()
        for s in samples:
            law.command(s)
        best = min(best, (time.perf_counter() - start) / len(samples))
    return best


def _reference(factory):
    """``factory``'s law with the re-timing's reference look-ahead (SVD, every step, every sample)."""

    def make(*args):
        law = factory(*args)
        if getattr(law, "retimer", None) is not None:
            law.retimer.lookahead, law.retimer.refresh = "svd", 1
        return law

    return make


def _config_law(pair):
    """The law of a configuration's run (its ``[task] controller`` and ``[qp]`` options)."""
    cfg = pair.config
    if cfg.qp_options or cfg.controller == "qp":
        return qp_factory(dict(cfg.qp_options or {}))
    return lambda system, gain, exp, law: exp.controller(system, gain, law)


def _timed(factory, times: list):
    """``factory``'s law with each call of its ``command`` timed into ``times`` [s]."""

    def make(*args):
        law = factory(*args)
        command = law.command

        def timed(sample):
            start = time.perf_counter()
            out = command(sample)
            if sample.k >= 0:  # not the settling before t = 0
                times.append(time.perf_counter() - start)
            return out

        law.command = timed
        return law

    return make


def example_fractions(repeat: int) -> None:
    """Each shipped example's law per sample in its own run, as a fraction of its control period.

    The law of the configuration, in the closed loop it runs in (``run_experiment`` of the
    file's task, servo and law), its ``command`` timed at every sample: the mean and the
    99th percentile over the run (best of ``repeat`` runs).
    """
    print(f"{'example':26s} {'law [us/sample]':>16s} {'of the period':>14s} {'p99':>7s}")
    adam = (adam_system(), VelocityServo.adam(), Experiment(), "integral")
    cases = [("adam default (section 6)", *adam, lambda s, g, e, law: e.controller(s, g, law))]
    for path in sorted((REPO / "examples").glob("*.toml")):
        pair = build_pair(path)
        cfg, factory = pair.config, _config_law(pair)
        cases.append((path.stem, pair.system, pair.servo, cfg.experiment, cfg.law, factory))
        if cfg.qp_options and cfg.qp_options.get("retime"):
            ref = ("  reference look-ahead", pair.system, pair.servo, cfg.experiment, cfg.law)
            cases.append((*ref, _reference(factory)))
    for name, system, servo, exp, law, factory in cases:
        best, compiled = None, np.inf
        for _ in range(max(1, repeat)):
            times = []
            run_experiment(system, law, exp, servo=servo, controller=_timed(factory, times))
            if best is None or np.mean(times) < np.mean(best):
                best = times
            if not name.startswith(" "):  # the same law compiled, if the run takes it
                compiled = min(compiled, _compiled_per_sample(system, servo, exp, law, factory))
        mean, p99, period = np.mean(best), np.percentile(best, 99), exp.control_period
        print(
            f"{name:26s} {1e6 * mean:16.1f} {100 * mean / period:13.1f}% {100 * p99 / period:6.1f}%"
        )
        if np.isfinite(compiled):
            label = "  compiled in the kernel"
            print(f"{label:26s} {1e6 * compiled:16.1f} {100 * compiled / period:13.1f}%"
                  f" {'-':>7s}  (Python / compiled {mean / compiled:.1f})")  # fmt: skip


def _compiled_per_sample(system, servo, exp, law, factory) -> float:
    """The compiled QP law's own time per sample in a run [s] (``inf``: the run keeps Python)."""
    laws = []

    def make(*args):
        laws.append(factory(*args))
        return laws[-1]

    run_experiment(system, law, exp, servo=servo, controller=make)
    run = getattr(laws[-1], "compiled_run", None)
    return np.inf if run is None or not run.samples else run.law_seconds / run.samples


def limits_real_time(repeat: int) -> None:
    """``examples/panda_limits.toml``'s run: real-time factor, shipped and reference look-ahead."""
    pair = build_pair(REPO / "examples" / "panda_limits.toml")
    cfg, factory = pair.config, config_controller(pair.config)
    cases = (("compiled", factory, "1"), ("Python", factory, "0"),
             ("reference", _reference(factory), "0"))  # fmt: skip
    walls = {name: np.inf for name, _, _ in cases}
    before = os.environ.get(LAW_ENV)
    try:
        for _ in range(repeat):  # interleaved rounds
            for name, ctl, env in cases:
                os.environ[LAW_ENV] = env
                start = time.perf_counter()
                run_experiment(
                    pair.system, cfg.law, cfg.experiment, servo=pair.servo, controller=ctl
                )
                walls[name] = min(walls[name], time.perf_counter() - start)
    finally:
        if before is None:
            os.environ.pop(LAW_ENV, None)
        else:
            os.environ[LAW_ENV] = before
    labels = {"compiled": "QP law compiled", "Python": "Python QP law",
              "reference": "Python, reference look-ahead"}  # fmt: skip
    for name, wall in walls.items():
        rt = cfg.experiment.duration / wall
        print(f"panda_limits run, {labels[name]:29s}: {wall:.3f} s wall, {rt:.1f}x real time")
    print(f"Python / compiled: {walls['Python'] / walls['compiled']:.2f}; "
          f"reference / Python: {walls['reference'] / walls['Python']:.2f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--examples-only", action="store_true", help="only the last two parts")
    args = ap.parse_args()
    print("load average at start: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    if not args.examples_only:
        law_costs(args.repeat)
    example_fractions(args.repeat)
    limits_real_time(args.repeat)
    print("load average at end: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


def law_costs(repeat: int) -> None:
    """The QP law against the pseudo-inverse law, per sample and over the ADAM run."""
    cases = []
    pair = build_pair(REPO / "examples" / "panda_limits.toml")
    exp = pair.config.experiment  # ships with inertia_feedforward = true and [qp] options
    options = dict(pair.config.qp_options or {})
    cases.append(("panda_limits", pair.system, pair.servo, exp, pair.config.law, options))
    plain = {k: v for k, v in options.items() if k != "retime"}
    cases.append(("panda, no retime", pair.system, pair.servo, exp, pair.config.law, plain))
    no_ff = dataclasses.replace(exp, inertia_feedforward=False)
    cases.append(("panda, neither", pair.system, pair.servo, no_ff, pair.config.law, plain))
    adam = ("adam section 6", adam_system(), VelocityServo.adam(), Experiment(), "integral", {})
    cases.append(adam)
    print(f"{'case':16s} {'pinv [us/sample]':>17s} {'qp [us/sample]':>15s} {'qp / pinv':>10s}")
    for name, system, servo, exp, law, opts in cases:
        rec = Recorder(exp.controller(system, servo.gain, law))
        run_experiment(system, law, exp, servo=servo, controller=rec)
        traj = getattr(rec, "trajectory", None)
        pinv = exp.controller(system, servo.gain, law)
        qp = qp_factory(opts)(system, servo.gain, exp, law)  # the [qp] table's law
        t_pinv = replay(pinv, rec.samples, repeat, traj)
        t_qp = replay(qp, rec.samples, repeat, traj)
        print(f"{name:16s} {1e6 * t_pinv:17.1f} {1e6 * t_qp:15.1f} {t_qp / t_pinv:10.2f}")
    system, exp = adam_system(), Experiment()
    walls = {}
    for controller in (None, "qp"):
        best = np.inf
        for _ in range(repeat):
            start = time.perf_counter()
            run_experiment(system, "integral", exp, controller=controller)
            best = min(best, time.perf_counter() - start)
        walls[controller or "pinv"] = best
    for name, wall in walls.items():
        print(f"adam section 6, {name:4s}: {wall:.3f} s wall, {exp.duration / wall:.0f}x real time")
    print(f"whole run qp / pinv: {walls['qp'] / walls['pinv']:.2f}")


if __name__ == "__main__":
    main()
