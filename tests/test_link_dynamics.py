"""Closed-chain dynamics of the ADAM pair in every link model.

For each model: the KKT solve against the independent free-flyer formulation
(``pin.constraintDynamics``), energy conservation with damping off (RK4), and
the experiment's reproduce path.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from flexarm import InvalidInputError
from flexarm.adam.system import adam_system
from flexarm.constraint import grasp_constraint
from flexarm.dynamics import forward_dynamics
from flexarm.integrator import (
    RK4,
    SemiImplicitEuler,
    highest_spring_frequency,
    project_to_constraint,
)
from flexarm.kkt import KKTSolver
from flexarm.reference import FreeFlyerReference
from flexarm.simulation import simulate
from flexarm.state import SystemState

MODELS = [("beam", 10), ("beam2", 10), ("precise", 2)]


@pytest.fixture(scope="module", params=MODELS, ids=[f"{m}{n}" for m, n in MODELS])
def system(request):
    model, segments = request.param
    return adam_system(model=model, segments=segments)


def _random_closed_states(system, n, seed):
    rng = np.random.default_rng(seed)
    fm = system.fmodel
    state = SystemState(system)
    out = []
    for _ in range(n):
        q = system.q0.copy()
        q[fm.theta_idx_v] += 0.1 * rng.standard_normal(fm.n_theta)
        q[fm.e_idx_q] = 2e-3 * rng.standard_normal(fm.n_e)
        state.update(q, np.zeros(system.nv))
        project_to_constraint(state)
        basis = scipy.linalg.null_space(grasp_constraint(state).A)
        v = basis @ rng.standard_normal(basis.shape[1])
        v *= 0.5 / np.max(np.abs(v))
        out.append((state.q.copy(), v, 2.0 * rng.standard_normal(fm.n_theta)))
    return out


def test_matches_free_flyer_constraint_dynamics(system):
    """ddq and the hands' wrenches agree with pin.constraintDynamics to 1e-8 relative."""
    ref = FreeFlyerReference(system)
    state = SystemState(system)
    solver = KKTSolver()
    dirs = [0, 1, 2, 5]  # x, y, z, rz: what the planar ADAM weld determines
    for q, v, tau in _random_closed_states(system, 5, 7):
        state.update(q, v)
        fd = forward_dynamics(state, tau, solver)
        r = ref.forward_dynamics(q, v, tau)
        scale = np.max(np.abs(r.ddq))
        np.testing.assert_allclose(fd.ddq, r.ddq, rtol=0, atol=1e-8 * scale)
        f_r_ref = 0.5 * (r.f_b[0] - r.f_b[1])
        f_scale = np.max(np.abs(r.f_b))
        np.testing.assert_allclose(fd.f_r[dirs], f_r_ref[dirs], rtol=0, atol=1e-8 * f_scale)
        np.testing.assert_allclose(fd.f_b[:, dirs], r.f_b[:, dirs], rtol=0, atol=1e-8 * f_scale)


def test_rk4_conserves_energy(system):
    """No damping, no torque: RK4 keeps the energy to 1e-3 of the initial spring energy.

    1 ms for 2 s where RK4 resolves the stiffest mode at 1 ms (omega dt <= 0.25;
    RK4's own damping, about (omega dt)^6/144 per step, is then negligible).
    Otherwise RK4 at 1 ms would be unstable or dissipative, so the step is
    0.125/omega_max: beam2 (slopes near 200 Hz) for 0.5 s, precise (torsion
    modes of several kHz) for 400 steps, a few torsion periods.
    """
    fm = system.fmodel
    omega = highest_spring_frequency(system)
    if omega * 1e-3 <= 0.25:
        dt, duration = 1e-3, 2.0
    else:
        dt = 0.125 / omega
        duration = 0.5 if dt >= 1e-4 else 400 * dt
    rng = np.random.default_rng(2)
    q = system.q0.copy()
    q[fm.e_idx_q] = 3e-3 * rng.standard_normal(fm.n_e)
    state = SystemState(system, q)
    project_to_constraint(state)
    traj = simulate(
        system,
        duration,
        dt,
        q0=state.q,
        v0=np.zeros(system.nv),
        method="rk4",
        damping=False,
        record_every=max(1, round(duration / dt / 40)),
    )
    E = traj.energy(system)
    spring0 = fm.spring_energy(state.q)
    assert spring0 > 1e-3
    assert np.max(np.abs(E - E[0])) < 1e-3 * spring0
    spring = np.array([fm.spring_energy(qk) for qk in traj.q])
    assert spring.min() < 0.99 * spring0  # the springs did move


def test_rk4_refuses_a_step_beyond_its_stability_limit():
    system = adam_system(model="precise", segments=2)
    omega = highest_spring_frequency(system)
    with pytest.raises(InvalidInputError) as info:
        RK4(system, 1e-3)
    assert info.value.field == "dt"
    assert f"{2 * np.sqrt(2) / omega:.3g}" in str(info.value)
    with pytest.raises(InvalidInputError) as info:
        SemiImplicitEuler(system, 1e-3, implicit_springs=False)
    assert f"{2 / omega:.3g}" in str(info.value)
    # The default makes such springs implicit instead.
    assert SemiImplicitEuler(system, 1e-3).implicit_springs


def test_highest_spring_frequency_of_one_station():
    """A single clamped station: sqrt(k/m), the joints' inertia out of the way."""
    from flexarm.clamped_link import clamped_link_model
    from flexarm.spec import FlexibleLinkSpec

    fm = clamped_link_model(FlexibleLinkSpec("rod", 0.3, 50.0, mass=0.4))

    class _Sys:  # the function only needs fmodel, model and q0
        fmodel = fm
        model = fm.model
        q0 = fm.neutral()

    k = 3 * 50.0 / 0.3**3
    assert highest_spring_frequency(_Sys()) == pytest.approx(np.sqrt(k / 0.4), rel=1e-12)


def test_paper_steps_stay_explicit(adam):
    """The paper model's springs are far inside the explicit limit: no implicit term."""
    integ = SemiImplicitEuler(adam, 1e-3)
    assert not integ.implicit_springs and integ._H_extra is None
