"""The look-ahead's joint rates through the Gram matrix (control/laws/lookahead.py).

Checked against the law's own SVD inverse of the full (rotated) task Jacobian, at random
configurations of the ADAM pair (12 x 6: J^T J) and of a Panda pair (12 x 14: J J^T),
undamped and damped; the singularity test against the singular values themselves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import lapack

from flexarm.adam.system import adam_system
from flexarm.control import Experiment
from flexarm.control.config.pair import build_pair
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.laws.lookahead import LawInverse, PositionLookahead, _singular
from flexarm.control.laws.task_kinematics import TaskKinematics
from flexarm.control.scenario.servo import VelocityServo

PANDA = Path(__file__).resolve().parents[1] / "examples" / "panda_pair.toml"
EPS = np.finfo(float).eps


@pytest.fixture(scope="module", params=["adam", "panda"])
def case(request):
    if request.param == "adam":
        system, gain = adam_system(), VelocityServo.adam().gain
    else:
        pair = build_pair(PANDA)
        system, gain = pair.system, pair.servo.gain
    return system, gain


def _configurations(system, rng, n=5):
    """The neutral configuration with the actuated joints moved by up to 0.3 rad."""
    th, out = system.fmodel.theta_idx_v, []
    for _ in range(n):
        dv = np.zeros(system.model.nv)
        dv[th] = rng.uniform(-0.3, 0.3, len(th))
        out.append(pin.integrate(system.model, system.q0, dv))
    return out


@pytest.mark.parametrize("damping", [0.0, 0.05])
def test_the_gram_rates_are_the_laws_svd_inverse(case, damping):
    system, gain = case
    law = Experiment().controller(system, gain, "paper")
    law.damping = damping
    inverse = LawInverse.of(law._pinv, PositionLookahead(system, law.selection).size)
    assert inverse == (law.rank, damping, law.singular_threshold)
    look, kin = PositionLookahead(system, law.selection), TaskKinematics(system)
    rng = np.random.default_rng(7)
    for q in _configurations(system, rng):
        p_dot = rng.uniform(-0.2, 0.2, 3)  # [m/s]
        J = kin.task_jacobian(q)  # rotated, as the law's
        rates = np.zeros(12)
        rates[:3] = p_dot
        want = law.pinv(J) @ (law.selection * rates)
        got = look.joint_rate(q, p_dot, inverse)
        s = np.linalg.svd(J, compute_uv=False)
        # Normal equations: the relative error grows as cond(J)^2 eps (the Gram matrix's).
        cond2 = (s[0] / s[-1]) ** 2 if damping == 0 else (s[0] ** 2 + damping**2) / damping**2
        tol = 10 * len(s) * min(cond2, (s[0] / s[-1]) ** 2) * EPS * np.abs(want).max()
        np.testing.assert_allclose(got, want, rtol=0, atol=tol)


def test_the_rotation_of_the_relative_rows_is_left_out(case):
    """J_0 is J with rows 6:12 rotated back by R_a: the same rows 0:6, the same singular values."""
    system, _ = case
    look, kin = PositionLookahead(system, np.ones(12)), TaskKinematics(system)
    q = _configurations(system, np.random.default_rng(3), 1)[0]
    J, J0 = kin.task_jacobian(q), look.jacobian(q).copy()
    scale = np.abs(J).max()
    np.testing.assert_allclose(J0[:6], J[:6], rtol=0, atol=4 * EPS * scale)
    s, s0 = (np.linalg.svd(M, compute_uv=False) for M in (J, J0))
    np.testing.assert_allclose(s0, s, rtol=0, atol=50 * EPS * s[0])


def _gram(ratio: float, n: int = 12, seed: int = 0):
    """A Gram matrix J J^T of a 12 x 14 J with sigma_n / sigma_1 = ``ratio``."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n + 2, n)))
    s = np.geomspace(1.0, ratio, n)
    J = (U * s) @ V.T
    G = J @ J.T
    L, info = lapack.dpotrf(G, lower=1, clean=1)
    assert info == 0
    return G, L


@pytest.mark.parametrize("ratio", [0.5, 0.05, 0.011, 2e-3, 1.2e-3, 8e-4, 1e-4])
def test_the_singularity_test_decides_as_the_singular_values(ratio):
    """Either side of the threshold 1e-3, also in the band where the bounds straddle it."""
    G, L = _gram(ratio)
    assert _singular(G, L, 1e-3) == (ratio < 1e-3)


def test_a_law_with_its_own_inverse_keeps_the_svd_path():
    system = adam_system()

    class Own(SymmetricHybridController):
        def pinv(self, J, svd=None):
            return np.linalg.pinv(J)

        _pinv = pinv

    exp, gain = Experiment(), VelocityServo.adam().gain
    own = Own(system, gain, exp.selection, exp.K_zp, exp.K_hp, exp.control_period)
    assert LawInverse.of(own._pinv, 6) is None
    assert LawInverse.of(lambda J, svd: np.linalg.pinv(J), 6) is None
    stock = exp.controller(system, gain, "paper")
    assert LawInverse.of(stock._pinv, stock.rank + 1) is None  # undamped, rank below the size
