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

Prints the best of ``--repeat`` for each. Run with ``python benchmarks/bench_controller.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.control.config.pair import build_pair
from flexarm.control.config.qp_table import qp_factory
from flexarm.control.laws.interface import ControlLaw
from flexarm.control.scenario.servo import VelocityServo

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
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
        t_pinv = replay(pinv, rec.samples, args.repeat, traj)
        t_qp = replay(qp, rec.samples, args.repeat, traj)
        print(f"{name:16s} {1e6 * t_pinv:17.1f} {1e6 * t_qp:15.1f} {t_qp / t_pinv:10.2f}")
    system, exp = adam_system(), Experiment()
    walls = {}
    for controller in (None, "qp"):
        best = np.inf
        for _ in range(args.repeat):
            start = time.perf_counter()
            run_experiment(system, "integral", exp, controller=controller)
            best = min(best, time.perf_counter() - start)
        walls[controller or "pinv"] = best
    for name, wall in walls.items():
        print(f"adam section 6, {name:4s}: {wall:.3f} s wall, {exp.duration / wall:.0f}x real time")
    print(f"whole run qp / pinv: {walls['qp'] / walls['pinv']:.2f}")


if __name__ == "__main__":
    main()
