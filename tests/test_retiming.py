"""The re-timing's look-ahead as shipped against its reference (control/laws/retiming.py).

The reference is the look-ahead before it was made cheaper: the law's SVD inverse of the
task Jacobian at every one of the 13 nodes of every sample (``lookahead = "svd"``,
``refresh = 1``). As shipped, the nodes' rates come from the Gram matrix
(control/laws/lookahead.py) and the predicted path is re-used for ``refresh`` samples.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexarm.control import run_experiment
from flexarm.control.config.pair import build_pair, config_controller
from flexarm.control.laws.task_kinematics import TaskKinematics

LIMITS_TOML = Path(__file__).resolve().parents[1] / "examples" / "panda_limits.toml"
EPS = np.finfo(float).eps
#: The kernel's KKT tolerance [N]: the sensed internal force is resolved to it (flexarm.kkt).
KKT_EPS_ABS = 1e-10


@pytest.fixture(scope="module")
def pair():
    return build_pair(LIMITS_TOML)


def _factory(pair, lookahead: str, refresh: int | None, made=None):
    base = config_controller(pair.config)

    def make(*args):
        law = base(*args)
        if made is not None:
            made.append(law)
        law.retimer.lookahead = lookahead
        if refresh is not None:
            law.retimer.refresh = refresh
        return law

    return make


def _run(pair, controller, **changes):
    cfg = pair.config
    exp = dataclasses.replace(cfg.experiment, **changes)
    return run_experiment(pair.system, cfg.law, exp, servo=pair.servo, controller=controller)


@pytest.fixture(scope="module")
def runs(pair):
    made = []
    return {
        "reference": _run(pair, _factory(pair, "svd", 1, made)),
        "plan": made[0].retimer.trajectory,  # the run's plan, as the loop gave it
        "shipped": _run(pair, config_controller(pair.config)),
        "still": _run(pair, config_controller(pair.config), motion_distance=0.0),
    }


def test_the_shipped_look_ahead_re_uses_the_path_for_one_step_of_plan_time(pair):
    law = config_controller(pair.config)(
        pair.system, pair.servo.gain, pair.config.experiment, pair.config.law
    )
    h = law.retimer.horizon / law.retimer.steps
    assert law.retimer.lookahead == "gram"
    assert law.retimer.refresh == round(h / pair.config.experiment.control_period) > 1


def test_the_internal_force_swings_no_more_than_with_the_reference(runs):
    """The swing (docs/controllers.md): largest F_rx off the run without motion [N]."""
    swing = {
        k: np.abs(runs[k].h[:, 6] - runs["still"].h[:, 6]).max() for k in ("reference", "shipped")
    }
    # Each F_rx is resolved to the KKT tolerance; the swing is a difference of two of them.
    assert swing["shipped"] <= swing["reference"] + 2 * KKT_EPS_ABS
    rate = {k: runs[k].law_log["plan_rate"] for k in ("reference", "shipped")}
    assert rate["shipped"].min() < 0.8  # it still re-times


def test_every_sample_the_gram_nodes_give_the_reference_rate(pair, runs):
    """refresh = 1: the same 13 nodes of every sample; r* to the Gram solve's rounding."""
    cfg = pair.config
    law = _factory(pair, "gram", 1)(pair.system, pair.servo.gain, cfg.experiment, cfg.law)
    ref = _factory(pair, "svd", 1)(pair.system, pair.servo.gain, cfg.experiment, cfg.law)
    result = runs["reference"]
    kin = TaskKinematics(pair.system)
    for retimer in (law.retimer, ref.retimer):
        retimer.start(runs["plan"])
    worst, cond = 0.0, 1.0
    for k in range(0, len(result.t), 10):
        q = result.configurations[k]
        for retimer in (law.retimer, ref.retimer):
            retimer.tau = result.t[k]
        got = law.retimer.rate_needed(q, law.limits.velocity_bound, law._pinv)
        want = ref.retimer.rate_needed(q, ref.limits.velocity_bound, ref._pinv)
        s = np.linalg.svd(kin.task_jacobian(q), compute_uv=False)
        cond = max(cond, s[0] / s[-1])
        worst = max(worst, abs(got - want) / want)
    # The normal equations lose cond(J)^2 eps per node; 13 nodes, each from the last.
    assert worst <= 13 * 100 * cond**2 * EPS
