"""The hybrid law's built-in terms compiled (control/scenario/compiled_terms.py, kernel/src/hybrid_terms.cpp).

The reference is the Python law on the same kernel plant (``FLEXARM_COMPILED_LAW=0``),
on the shipped UR5 pair (gravity compensation, velocity feed-forward), the same pair
with the URDF's joint friction, the friction feed-forward and the K_zi integral, and
the shipped Panda and xArm7 pairs (the redundant arms' posture task; the xArm7's with
friction, K_zi and gravity). ``ur5_joints`` (flexible joints, motor-side sensing) keeps
the Python law: the kernel runs no measured-state view.

Tolerances. Gravity compensation, the velocity feed-forward and the position integral
are each the Python term's IEEE operations in its order (Pinocchio's own
``computeGeneralizedGravity``, elementwise products and sums, ``numpy.clip``'s
comparisons): every recorded column must be the same double, so the tolerance is
none. The friction feed-forward's ``tanh`` is the C library's, while NumPy uses its
own SIMD ``tanh`` (they differ by about an ulp at some arguments), and the posture
task's null-space projector comes from Eigen's SVD instead of LAPACK's (the same
projector to a few ulps). How far such differences travel through the closed loop is
measured, not guessed: the Python run is repeated with the term's output scaled by
``1 ± 4 eps`` and ``1 ± 16 eps`` (coherent errors of 4 and 16 ulps at every sample,
against the libraries' sign-varying differences of about an ulp), and the compiled
run must stay within four times the largest of those runs' differences of each
column (the loop's response to ulp-sized errors is irregular: steep ``tanh`` at a
small velocity band), plus the rounding of the column's own scale (8 eps).

The UR5 pair's square J_Dtheta takes the compiled law's default least-squares
inverse (Householder QR, flexarm.kernel_law), the same solution as the Python law's
pseudo-inverse to rounding: the bit-for-bit tests pin the SVD's pseudo-inverse
(``FLEXARM_LAW_INVERSE=svd``), and the default is measured like a term, by the
pseudo-inverse scaled by ``1 ± 4 eps`` and ``1 ± 16 eps``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexarm.control import run_experiment
from flexarm.control.config.loader import parse_config, tomllib
from flexarm.control.config.pair import build_pair
from flexarm.control.laws.friction_feedforward import FrictionFeedforward
from flexarm.control.laws.gains import PositionIntegral
from flexarm.control.laws.gravity_compensation import GravityCompensation
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.laws.posture import PostureTerm
from flexarm.control.scenario import compiled_law as compiled_module
from flexarm.control.scenario.compiled_terms import term_constants
from flexarm.control.scenario.run_setup import prepare_run
from flexarm.exceptions import SingularityError
from flexarm.kernel import AVAILABLE
from flexarm.kernel_law import INVERSE_ENV, LAW_ENV

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="the compiled kernel is not built")

REPO = Path(__file__).resolve().parents[1]
EPS = np.finfo(float).eps
ARRAYS = ("t", "z", "h", "f_r_solver", "deflections", "report", "closure", "references",
          "command", "theta", "theta_dot", "configurations", "feedforward_torque")  # fmt: skip


def _pair(data: dict, duration: float, **task):
    data = dict(data, task=dict(data["task"], duration=duration, **task))
    cfg = parse_config(data, REPO / "examples")
    return cfg, build_pair(cfg)


def _example(name: str) -> dict:
    return tomllib.loads((REPO / "examples" / f"{name}.toml").read_text())


@pytest.fixture(scope="module")
def ur5():
    return _pair(_example("ur5_pair"), 1.2)


@pytest.fixture(scope="module")
def xarm7():
    return _pair(_example("xarm7_friction"), 1.2)


@pytest.fixture(scope="module")
def panda():
    return _pair(_example("panda_pair"), 0.8)


@pytest.fixture(scope="module")
def ur5_friction(ur5_friction_urdf):
    """The UR5 pair with the URDF's joint friction (conftest.ur5_friction_urdf)."""
    data = _example("ur5_pair")
    data["arm"] = [dict(a, urdf=str(ur5_friction_urdf.path)) for a in data["arm"]]
    return _pair(data, 1.2, friction_feedforward=True, K_zi=5.0)


def _run(monkeypatch, pair_cfg, compiled: bool, experiment=None, law=None):
    """A run with the compiled law or the Python law: (result, compiled calls)."""
    cfg, pair = pair_cfg
    calls = []
    original = compiled_module.run_compiled

    def spy(*args):
        calls.append(1)
        return original(*args)

    monkeypatch.setattr(compiled_module, "run_compiled", spy)
    monkeypatch.setenv(LAW_ENV, "1" if compiled else "0")
    exp = cfg.experiment if experiment is None else experiment
    result = run_experiment(
        pair.system, cfg.law, exp, servo=pair.servo, kernel="compiled", controller=law
    )
    return result, len(calls)


def _both(monkeypatch, pair_cfg):
    """The compiled and the Python law's runs, the compiled loop having run only in the first."""
    compiled, n_compiled = _run(monkeypatch, pair_cfg, True)
    python, n_python = _run(monkeypatch, pair_cfg, False)
    assert (n_compiled, n_python) == (1, 0)
    return compiled, python


def _fields(a, b):
    for field in ARRAYS:
        x, y = getattr(a, field), getattr(b, field)
        if x is None or y is None:
            assert x is y, field
            continue
        yield field, np.asarray(x, dtype=float), np.asarray(y, dtype=float)


def test_gravity_and_velocity_feedforward_bit_for_bit(monkeypatch, ur5):
    monkeypatch.setenv(INVERSE_ENV, "svd")  # the SVD's pseudo-inverse: Python's arithmetic
    cfg, _ = ur5
    assert cfg.experiment.gravity_compensation and cfg.experiment.velocity_feedforward
    compiled, python = _both(monkeypatch, ur5)
    for field, a, b in _fields(compiled, python):
        np.testing.assert_array_equal(a, b, err_msg=field)
    # gravity compensation is not zero on this arm: the term was exercised
    assert np.abs(compiled.report).max() > 0


def test_the_least_squares_inverse_to_rounding(monkeypatch, ur5):
    # the default inverse of the square 12 x 12 J_Dtheta: Householder QR (kernel_law)
    compiled, python = _both(monkeypatch, ur5)
    perturbed = _perturbed_runs(monkeypatch, ur5, SymmetricHybridController, "_pinv")
    _assert_within_rounding(compiled, python, perturbed)


def test_friction_and_position_integral_to_rounding(monkeypatch, ur5_friction):
    cfg, _ = ur5_friction
    assert cfg.experiment.friction_feedforward and np.any(cfg.experiment.K_zi)
    compiled, python = _both(monkeypatch, ur5_friction)
    assert np.abs(python.feedforward_torque).max() > 0  # the term was exercised
    perturbed = _perturbed_runs(monkeypatch, ur5_friction, FrictionFeedforward, "torque")
    # and the least-squares inverse of its square J_Dtheta (kernel_law)
    perturbed += _perturbed_runs(monkeypatch, ur5_friction, SymmetricHybridController, "_pinv")
    _assert_within_rounding(compiled, python, perturbed)


def test_posture_task_to_rounding(monkeypatch, panda):
    # the redundant Pandas: posture task, gravity compensation, velocity feed-forward
    law = prepare_run(panda[1].system, panda[0].law, panda[0].experiment, panda[1].servo).law
    assert law.posture is not None
    compiled, python = _both(monkeypatch, panda)
    perturbed = _perturbed_runs(monkeypatch, panda, PostureTerm, "joint_rate")
    _assert_within_rounding(compiled, python, perturbed)


def _perturbed_runs(monkeypatch, pair_cfg, cls, method: str) -> list:
    """Python runs with ``cls.method``'s output scaled by 1 +- 4 eps and 1 +- 16 eps."""
    original = getattr(cls, method)
    runs = []
    for factor in (1 + 4 * EPS, 1 - 4 * EPS, 1 + 16 * EPS, 1 - 16 * EPS):
        with monkeypatch.context() as m:
            m.setattr(cls, method, lambda self, *a, f=factor: original(self, *a) * f)
            runs.append(_run(m, pair_cfg, False)[0])
    return runs


def test_xarm7_friction_example_to_rounding(monkeypatch, xarm7):
    # the shipped xArm7 pair: friction feed-forward, K_zi, posture task, gravity, velocity
    cfg, _ = xarm7
    assert cfg.experiment.friction_feedforward and np.any(cfg.experiment.K_zi)
    compiled, python = _both(monkeypatch, xarm7)
    perturbed = _perturbed_runs(monkeypatch, xarm7, FrictionFeedforward, "torque")
    perturbed += _perturbed_runs(monkeypatch, xarm7, PostureTerm, "joint_rate")
    _assert_within_rounding(compiled, python, perturbed)


def _assert_within_rounding(compiled, python, perturbed) -> None:
    """Each column within 4x the perturbed runs' largest difference, plus 8 eps of its scale."""
    for field, a, b in _fields(compiled, python):
        spread = max(np.abs(np.asarray(getattr(r, field), float) - b).max() for r in perturbed)
        reach = 4 * spread + 8 * EPS * max(np.abs(b).max(), 1.0)
        assert np.abs(a - b).max() <= reach, field


def test_the_integrals_are_handed_back(monkeypatch, ur5):
    # the K_zi integral without friction: bit for bit, and zeta handed back to the term
    monkeypatch.setenv(INVERSE_ENV, "svd")
    cfg, pair = ur5
    exp = dataclasses.replace(cfg.experiment, K_zi=5.0)
    states, runs = [], []
    for compiled in (True, False):
        law = prepare_run(pair.system, cfg.law, exp, pair.servo, None).law
        runs.append(_run(monkeypatch, ur5, compiled, exp, law))
        states.append(law.terms.find(PositionIntegral).state.copy())
    assert [n for _, n in runs] == [1, 0]
    assert np.any(states[0] != 0.0)
    np.testing.assert_array_equal(states[0], states[1])
    for field, a, b in _fields(runs[0][0], runs[1][0]):
        np.testing.assert_array_equal(a, b, err_msg=field)


def test_a_singular_sample_raises_as_python_with_the_posture_task(monkeypatch, panda):
    # a threshold above every conditioning of J_Dtheta, no rest start: the compiled run stops
    # at sample 0 and hands it to the Python law, whose posture task needs the sampled state
    cfg, pair = panda
    exp = dataclasses.replace(cfg.experiment, rest_start=False, duration=0.1)
    messages = []
    for compiled in (True, False):
        base = prepare_run(pair.system, cfg.law, exp, pair.servo).law
        args = (base.servo_gain, base.selection, base.K_zp, base.K_hp, base.control_period)
        law = SymmetricHybridController(
            pair.system, *args, law=cfg.law, K_i=base.K_i, singular_threshold=0.999
        )
        assert law.posture is not None and term_constants(law) is not None
        with pytest.raises(SingularityError) as info:
            _run(monkeypatch, panda, compiled, exp, law)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_other_terms_keep_python(monkeypatch, ur5):
    cfg, pair = ur5
    exp = dataclasses.replace(cfg.experiment, inertia_feedforward=True)
    _, n = _run(monkeypatch, ur5, True, exp)
    assert n == 0  # the inertia feed-forward is not compiled: the Python law
    law = prepare_run(pair.system, cfg.law, cfg.experiment, pair.servo, None).law
    assert term_constants(law) is not None
    gravity = law.terms.find(GravityCompensation)
    gravity.sample_torque = lambda state: None  # an instance that overrides its method
    assert term_constants(law) is None


def test_a_held_integral_or_a_subclassed_term_keeps_python(ur5_friction):
    cfg, pair = ur5_friction
    law = prepare_run(pair.system, cfg.law, cfg.experiment, pair.servo, None).law
    assert term_constants(law) is not None
    law.terms.find(PositionIntegral).hold = True
    assert term_constants(law) is None

    class MyGravity(GravityCompensation):
        pass

    args = (law.servo_gain, law.selection, law.K_zp, law.K_hp, law.control_period)
    for term, compiled in ((GravityCompensation(), True), (MyGravity(), False)):
        other = SymmetricHybridController(pair.system, *args, law=cfg.law, terms=[term])
        assert (term_constants(other) is not None) is compiled
