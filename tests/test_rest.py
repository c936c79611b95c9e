"""Runs start at the controller's own rest (flexarm.control.scenario.rest).

Before t = 0 the loop settles with the pre-start targets (pose held, zero
internal wrench); the shipped Panda and UR5 examples, run with zero targets and
no motion, must then hold their initial internal wrench for the whole run, and
with their own targets the internal force must move from its start toward the
target without an excursion of the opposite sign. ADAM's start already is a
rest: nothing is settled and its results are unchanged.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.control.config.pair import build_pair
from flexarm.control.scenario import rest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = ("panda_pair", "ur5_pair")


@pytest.fixture(scope="module", params=EXAMPLES)
def pair(request):
    return build_pair(REPO / "examples" / f"{request.param}.toml")


def _run(pair, kernel="auto", **changes):
    exp = dataclasses.replace(pair.config.experiment, **changes)
    return run_experiment(pair.system, pair.config.law, exp, servo=pair.servo, kernel=kernel)


def _zero(**extra):
    return dict(internal_force=0.0, internal_moment=0.0, motion_distance=0.0, **extra)


def test_a_rest_is_a_rest(pair):
    r = _run(pair, **_zero())
    assert r.rest.periods > 0  # these starts were not at rest
    dh = np.abs(r.h[:, 6:] - r.h[0, 6:])
    assert dh[:, :3].max() <= 0.1 and dh[:, 3:].max() <= 0.01  # [N], [N m]
    # Deflections start where the closed loop holds them (the old start was 0.3 mm off).
    assert np.abs(r.deflections - r.deflections[0]).max() < 1e-5  # [m]
    assert np.abs(r.theta_dot[0]).max() < pair.config.experiment.rest_tolerance * 10


def test_the_old_start_was_not_at_rest(pair):
    r = _run(pair, rest_start=False, **_zero())
    assert r.rest is None
    assert np.abs(r.h[:, 6:9] - r.h[0, 6:9]).max() > 1.0  # the artifact of issue 21 [N]


def test_the_internal_force_moves_toward_its_target_without_opposite_excursion(pair):
    r = _run(pair)
    target = pair.config.experiment.internal_wrench()[:3]
    start = r.h[0, 6:9]
    direction = (target - start) / np.linalg.norm(target - start)
    progress = (r.h[:, 6:9] - start) @ direction
    # Never on the other side of the start (beyond the wrench a rest holds, 0.1 N).
    assert progress.min() >= -0.1
    assert progress[-1] > 0.9 * np.linalg.norm(target - start)


@pytest.mark.skipif(not fk.AVAILABLE, reason="no compiled kernel")
def test_both_paths_settle_to_the_same_rest(pair):
    ck = _run(pair, "compiled", duration=0.05, **_zero())
    py = _run(pair, "python", duration=0.05, **_zero())
    assert ck.rest.periods == py.rest.periods
    np.testing.assert_allclose(ck.configurations[0], py.configurations[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ck.h[0], py.h[0], rtol=0, atol=1e-6)


def test_adams_start_is_already_at_rest():
    system = adam_system()
    exp = dataclasses.replace(Experiment(), duration=0.05)
    r = run_experiment(system, "paper", exp)
    assert r.rest.periods == 0 and r.rest.acceleration < 1e-8
    off = run_experiment(system, "paper", dataclasses.replace(exp, rest_start=False))
    np.testing.assert_array_equal(r.report, off.report)


# ---------------------------------------------------------------- the kept rest test
# start_acceleration keeps what it computes at q0 before the law's command (a
# _RestProbe per system and q0) and its second solve per commanded torque. Each kept
# answer is compared with the solved test (today's code path, _solved_acceleration)
# bit for bit: the same deterministic solves on the same inputs, so equality is exact.


def _context(system, law: str, exp=None):
    """The loop context of a run of ``law`` on ``system`` with its pre-start targets set."""
    from flexarm.control.scenario.run_setup import prepare_run
    from flexarm.control.scenario.sample_loop import _LoopContext

    setup = prepare_run(system, law, exp or Experiment())
    ctx = _LoopContext(system, setup.law, setup.desired, setup.servo_gain)
    ctx.rest_targets = (setup.desired.z[0].copy(), np.zeros(12))
    return ctx, setup.q0


def _kept(ctx, q0) -> float:
    acc = rest.start_acceleration(ctx, q0)
    ctx.law.reset()  # as settle does: the test's command leaves no state in the law
    return acc


def _solved(ctx, q0) -> float:
    acc = rest._solved_acceleration(ctx, q0, None)
    ctx.law.reset()
    return acc


def _deflected(system, q0, size: float) -> np.ndarray:
    """``q0`` with every deflection moved by ``size`` [m, rad]: not a rest."""
    q = q0.copy()
    q[system.fmodel.e_idx_q] += size
    return q


def test_the_kept_rest_test_is_the_solved_one_bit_for_bit():
    system = adam_system()
    (paper, q0), (integral, _) = _context(system, "paper"), _context(system, "integral")
    assert rest._probe_allowed(paper) and rest._probe_allowed(integral)
    for q in (q0, _deflected(system, q0, 1e-4)):
        # paper first: the probe is made and its own solver's second solve used once;
        # integral then commands another torque: a fresh solver solves both again
        first = [_kept(ctx, q) for ctx in (paper, integral)]
        again = [_kept(ctx, q) for ctx in (paper, integral)]  # from the kept torques
        solved = [_solved(ctx, q) for ctx in (paper, integral)]
        assert first == again == solved
    assert solved[0] > rest.REST_ACCELERATION and solved[0] != solved[1]  # two torques
    assert _solved(paper, q0) < rest.REST_ACCELERATION  # ADAM's start is a rest


def test_a_start_not_at_rest_still_settles_with_the_kept_test(monkeypatch):
    """ADAM with gravity tilted along y: the servos hold no torque at the start, so it
    settles; the run is the solved test's run, bit for bit, on a second run as well."""
    exp = dataclasses.replace(Experiment(), duration=0.1)
    runs = []
    for kept in (True, True, False):
        system = adam_system() if not runs or not kept else runs[0][0]
        system.model.gravity.linear = np.array([0.0, -0.5, -9.81])  # [m/s^2]
        if not kept:
            monkeypatch.setattr(rest, "_probe_allowed", lambda ctx: False)
        runs.append((system, run_experiment(system, "paper", exp)))
    (_, a), (_, b), (_, c) = runs
    assert a.rest.periods > 0 and a.rest.acceleration > rest.REST_ACCELERATION
    for r in (b, c):
        assert r.rest == a.rest
        np.testing.assert_array_equal(r.report, a.report)
        np.testing.assert_array_equal(r.configurations, a.configurations)


def test_the_kept_test_follows_a_system_edited_in_place():
    """A system at rest, its gravity then tilted in place: the test is asked afresh
    (a start that settles, as a fresh system with that gravity has it)."""
    exp = dataclasses.replace(Experiment(), duration=0.1)
    system = adam_system()
    assert run_experiment(system, "paper", exp).rest.periods == 0
    tilted = np.array([0.0, -0.5, -9.81])  # [m/s^2]
    system.model.gravity.linear = tilted
    edited = run_experiment(system, "paper", exp)
    fresh = adam_system()
    fresh.model.gravity.linear = tilted
    again = run_experiment(fresh, "paper", exp)
    assert edited.rest.periods > 0 and edited.rest == again.rest
    np.testing.assert_array_equal(edited.report, again.report)


def test_the_kept_test_keeps_its_own_configuration():
    """The probe holds a copy of ``q0``: the caller's array stays writable, and editing it
    afterwards changes neither the kept answer nor a later one."""
    system = adam_system()
    ctx, q0 = _context(system, "paper")
    q = _deflected(system, q0, 1e-4)
    first = _kept(ctx, q)
    assert q.flags.writeable
    q_before = q.copy()
    q[system.fmodel.e_idx_q] += 1e-3  # the caller's array edited in place
    assert _kept(ctx, q_before) == first == _solved(ctx, q_before)
    assert _kept(ctx, q) == _solved(ctx, q) != first
