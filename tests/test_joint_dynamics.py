"""URDF joint damping and Coulomb friction (flexarm.joint_dynamics) in the integrators.

The test system (``pendulum_pair`` of conftest.py) is two identical pendulums whose tips hold a light box, their
axes on one line: welded, they swing as one single-degree-of-freedom pendulum,
whose linearised model :math:`I\\ddot\\phi + 2c\\dot\\phi + k\\phi = 0` is built
here independently of the integrators from Pinocchio's mass matrix and gravity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexarm.dynamics import forward_dynamics, generalized_force
from flexarm.exceptions import InvalidInputError, URDFError
from flexarm.joint_dynamics import DEFAULT_FRICTION_BAND, JointDynamics, read_joint_dynamics
from flexarm.model import FlexibleModel
from flexarm.simulation import simulate
from flexarm.state import SystemState


def linear_model(system) -> tuple[float, float]:
    """Inertia [kg m^2] and gravity stiffness [N m/rad] of the welded swing at rest."""
    model, data = system.model, system.model.createData()
    ones = np.ones(2)
    M = pin.crba(model, data, np.zeros(2))
    inertia = float(ones @ (np.triu(M) + np.triu(M, 1).T) @ ones)
    h = 1e-6
    g = [ones @ pin.rnea(model, data, np.full(2, x), np.zeros(2), np.zeros(2)) for x in (-h, h)]
    return inertia, float((g[1] - g[0]) / (2 * h))


def peaks(t, x):
    """Times and values of the local maxima of ``x`` (parabolic refinement)."""
    out = []
    for k in range(1, len(x) - 1):
        if x[k] > x[k - 1] and x[k] >= x[k + 1]:
            a, b, c = x[k - 1], x[k], x[k + 1]
            s = 0.5 * (a - c) / (a - 2 * b + c)
            out.append((t[k] + s * (t[1] - t[0]), b - 0.25 * (a - c) * s))
    return np.array(out)


DAMPING = 0.05  # [N m s/rad] per joint


@pytest.fixture(scope="module")
def damped(pendulum_pair):
    return pendulum_pair(DAMPING, 0.0, 0.05)


def expected_decrement(system) -> float:
    inertia, k = linear_model(system)
    lam = np.roots([inertia, 2 * DAMPING, k])[0]
    return float(2 * np.pi * abs(lam.real) / abs(lam.imag))


@pytest.mark.parametrize(("method", "dt"), [("semi-implicit", 2e-3), ("rk4", 5e-3)])
def test_damping_gives_the_linear_log_decrement(damped, method, dt):
    tr = simulate(damped, 3.2, dt, method=method)
    pk = peaks(tr.t, tr.q[:, 0])
    assert len(pk) >= 2
    # The start (t = 0, 0.05 rad, at rest) is the first maximum.
    measured = np.log(0.05 / pk[-1, 1]) / len(pk)
    np.testing.assert_allclose(measured, expected_decrement(damped), rtol=0.02)
    # Both arms swing together (the weld holds).
    np.testing.assert_allclose(tr.q[:, 0], tr.q[:, 1], atol=1e-6)


def test_damping_off_keeps_the_swing(damped, pendulum_pair):
    free = pendulum_pair(DAMPING, 0.0, 0.05, joint_dynamics=False)
    assert free.fmodel.joint_dynamics is None
    assert damped.fmodel.joint_dynamics is not None
    tr = simulate(free, 1.6, 2e-3)
    pk = peaks(tr.t, tr.q[:, 0])
    # Undamped: the next peak is back at the start angle (symplectic step).
    np.testing.assert_allclose(pk[-1, 1], 0.05, rtol=2e-3)


def test_generalized_force_holds_the_friction_torque(damped, pendulum_pair):
    state = SystemState(damped, damped.q0, np.array([0.3, 0.3]))
    with_jd = generalized_force(state, np.zeros(2))
    free = pendulum_pair(DAMPING, 0.0, 0.05, joint_dynamics=False)
    without = generalized_force(SystemState(free, free.q0, state.v), np.zeros(2))
    np.testing.assert_allclose(with_jd - without, -DAMPING * state.v, rtol=1e-12)
    # forward_dynamics sees it: the damping decelerates the swing.
    fd1 = forward_dynamics(state, np.zeros(2))
    fd0 = forward_dynamics(SystemState(free, free.q0, state.v), np.zeros(2))
    assert fd1.ddq[0] < fd0.ddq[0]


def test_coulomb_friction_stops_the_swing_inside_the_band(pendulum_pair):
    start = 0.2
    probe = pendulum_pair(0.0, 0.0, start)
    _, k = linear_model(probe)
    band = 0.03  # rest band [rad]: gravity torque of the pair below 2 F_c
    friction = 0.5 * k * band
    system = pendulum_pair(0.0, friction, start)
    tr = simulate(system, 4.0, 2e-3)
    # Linear oscillator with Coulomb friction: each half swing loses 2 * band.
    amplitude, sign = start, 1.0
    while amplitude > band:
        amplitude, sign = amplitude - 2 * band, -sign
    predicted = sign * amplitude
    final = tr.q[-1, 0]
    assert abs(final) > 0.1 * band  # stopped away from the bottom
    assert abs(final) < band
    assert abs(tr.v[-1, 0]) < DEFAULT_FRICTION_BAND  # within the velocity band
    np.testing.assert_allclose(final, predicted, atol=0.2 * band)
    # Without friction it would still swing with nearly the full amplitude.
    assert np.max(np.abs(tr.q[-400:, 0])) < band


def test_linearization_is_the_derivative():
    rng = np.random.default_rng(3)
    jd = JointDynamics(rng.uniform(0, 1, 4), rng.uniform(0, 2, 4), 0.01)
    v = rng.uniform(-0.03, 0.03, 4)
    lin = jd.linearization(v)
    h = 1e-7
    fd = -(jd.torque(v + h) - jd.torque(v - h)) / (2 * h)
    np.testing.assert_allclose(lin.slope, fd, rtol=1e-6)
    np.testing.assert_allclose(lin.torque, jd.torque(v))


@pytest.mark.parametrize("attr", ["damping", "friction"])
def test_negative_urdf_values_are_refused(attr, pendulum_urdf):
    kw = {"damping": 0.0, "friction": 0.0, attr: -0.1}
    with pytest.raises(URDFError, match=rf"'swing'.*{attr}.*-0\.1.*>= 0"):
        FlexibleModel.from_urdf(pendulum_urdf(**kw))
    # Refused even when the joint dynamics are switched off.
    with pytest.raises(URDFError, match=attr):
        FlexibleModel.from_urdf(pendulum_urdf(**kw), joint_dynamics=False)


def test_bad_band_is_refused(pendulum_urdf):
    model = FlexibleModel.from_urdf(pendulum_urdf(0.1, 0.1)).model
    with pytest.raises(InvalidInputError, match="friction_band"):
        read_joint_dynamics(model, [0], velocity_band=0.0)


def test_forward_dynamics_matches_the_free_flyer_reference(pendulum_pair):
    """Damping and friction in ``forward_dynamics`` = ``pin.constraintDynamics`` with them."""
    from flexarm.reference import FreeFlyerReference

    system = pendulum_pair(0.3, 0.2, 0.3, friction_band=0.05)
    ref = FreeFlyerReference(system)
    for v in (0.01, -0.2, 0.6):
        state = SystemState(system, system.q0, np.array([v, v]))
        fd = forward_dynamics(state, np.array([0.1, -0.05]))
        out = ref.forward_dynamics(system.q0, state.v, np.array([0.1, -0.05]))
        np.testing.assert_allclose(fd.ddq, out.ddq, rtol=1e-7, atol=1e-9)
        # And the friction torque is the documented law.
        jd = system.fmodel.joint_dynamics
        np.testing.assert_allclose(
            jd.torque(state.v), -0.3 * state.v - 0.2 * np.tanh(state.v / 0.05), rtol=1e-14
        )
