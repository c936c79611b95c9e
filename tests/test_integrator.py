"""Time integration of the closed chain: energy, dissipation and statics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import flexarm.integrator as integrator
from flexarm import InvalidInputError
from flexarm.adam.params import PARAMS
from flexarm.adam.system import adam_system
from flexarm.dynamics import forward_dynamics
from flexarm.integrator import SemiImplicitEuler, project_to_constraint
from flexarm.simulation import simulate
from flexarm.state import SystemState

_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": [0.0, 0.0, 1.0]}


def _deflected(system, scale):
    """``system`` at rest with every spring deflected, projected onto the constraint.

    Deflections of ``scale`` times (3, 4, -4, 5) mm (link3 y, z; link5 y, z).
    Arm 2 mirrors arm 1 (in-plane deflections change sign, vertical ones do
    not) so that the deflected hands still meet; the projection then only
    trims what is left.
    """
    fm = system.fmodel
    e1 = scale * np.array([3e-3, 4e-3, -4e-3, 5e-3])
    e = np.concatenate([e1, e1 * np.array([-1.0, 1.0, -1.0, 1.0])])
    q = system.q0.copy()
    q[fm.e_idx_q] = e
    state = SystemState(system, q, np.zeros(system.nv))
    project_to_constraint(state)
    assert np.min(np.abs(fm.deflections(state.q))) > 0.5 * scale * 1e-3
    return state.q.copy()


@pytest.fixture(scope="module")
def deflected(adam):
    return _deflected(adam, 1.0)


def test_rk4_conserves_energy(adam, deflected, monkeypatch):
    """No damping, zero torque, RK4 at 1 ms for 5 s: energy within 1 %.

    Total energy is kinetic + gravity + spring; the reference is the initial
    spring energy. Every forward-dynamics call of the run must also satisfy
    A q'' + A' q' = 0 to 1e-9.
    """
    residuals = []
    original = integrator.forward_dynamics

    def recording(*args, **kwargs):
        fd = original(*args, **kwargs)
        residuals.append(fd.residual)
        return fd

    monkeypatch.setattr(integrator, "forward_dynamics", recording)
    fm = adam.fmodel
    traj = simulate(
        adam,
        5.0,
        1e-3,
        q0=deflected,
        v0=np.zeros(adam.nv),
        method="rk4",
        damping=False,
        record_every=10,
    )
    assert len(residuals) == 4 * 5000
    assert max(residuals) < 1e-9
    assert traj.t[-1] == pytest.approx(5.0)
    E = traj.energy(adam)
    spring0 = fm.spring_energy(deflected)
    assert spring0 > 0.05  # [J]: a few mm on springs of 5-19 kN/m
    assert np.max(np.abs(E - E[0])) < 0.01 * spring0
    assert np.max(traj.closure) < 1e-6
    # Something happened: the springs oscillated and exchanged energy.
    spring = np.array([fm.spring_energy(q) for q in traj.q])
    assert spring.min() < 0.5 * spring0
    # Energy is independently the sum of 1/2 v^T M v, m g h and 1/2 k e^2.
    model = adam.model
    data = model.createData()
    q, v = traj.q[-1], traj.v[-1]
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.centerOfMass(model, data, q)
    mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    gravity = -mass * model.gravity.linear @ data.com[0]
    e = fm.deflections(q)
    expected = (
        0.5 * v @ M @ v
        + gravity
        + 0.5 * sum(s.stiffness * x**2 for s, x in zip(fm.springs, e, strict=True))
    )
    np.testing.assert_allclose(E[-1], expected, rtol=1e-9)


def test_semi_implicit_dissipates(adam):
    """With structural damping the semi-implicit step loses energy, keeps the grasp.

    Half the deflections of the RK4 test (1.5-2.5 mm): the velocity-level loop
    closure of this scheme leaves an O(dt^2 |v|^2) position drift, which peaks
    at about 2e-6 m in the first oscillations with the full 3-5 mm.
    """
    q0 = _deflected(adam, 0.5)
    traj = simulate(
        adam, 2.0, 1e-3, q0=q0, v0=np.zeros(adam.nv), method="semi-implicit", damping=True
    )
    E = traj.energy(adam)
    assert E[-1] < E[0]
    # Monotone-ish: the energy envelope over 0.25 s windows never grows.
    windows = E[1:].reshape(8, -1).max(axis=1)
    assert np.all(np.diff(windows) <= 1e-9)
    assert np.max(traj.closure) < 1e-6


def test_simulate_rejects_bad_arguments(adam):
    with pytest.raises(InvalidInputError):
        simulate(adam, 0.01, 1e-3, method="euler")
    with pytest.raises(InvalidInputError):
        simulate(adam, 0.01, -1e-3)
    with pytest.raises(InvalidInputError):
        simulate(adam, 0.01, 1e-3, torque=lambda t, s: np.zeros(2))


@pytest.fixture(scope="module")
def squeezed():
    """ADAM without gravity squeezing the box with 10 N, settled to rest.

    Joint torques tau = A_theta(q0)^T f_d put the internal force f_d along the
    object's x axis (hand 1 towards hand 2, a squeeze). The arms are free apart
    from a velocity servo with zero command (joint damping that vanishes at
    rest); the semi-implicit step runs 3 s at 1 ms.
    """
    system = adam_system()
    system.model.gravity.linear[:] = 0.0
    fm = system.fmodel
    state = SystemState(system)
    force = PARAMS.value("desired_internal_force")
    f_d = np.concatenate([force * system.object.placement.rotation[:, 0], np.zeros(3)])
    A = state.J_object[0] - state.J_object[1]
    tau = A[:, fm.theta_idx_v].T @ f_d
    servo = np.tile([40.0, 20.0, 3.0], 2)  # [N m s/rad]
    step = SemiImplicitEuler(system, 1e-3, damping=True)
    for _ in range(3000):
        step.step(state, tau, servo_gain=servo)
    return system, state, tau, f_d


def test_squeeze_reaches_rest(squeezed):
    _, state, tau, _ = squeezed
    assert np.max(np.abs(state.v)) < 1e-4
    assert np.max(np.abs(state.closure_error())) < 1e-6
    fd = forward_dynamics(state, tau)
    assert np.max(np.abs(fd.ddq)) < 1e-2


def test_squeeze_deflections_are_compliance_times_force(squeezed):
    """At rest without gravity each spring carries the hand force: k e = axis . F."""
    system, state, tau, _ = squeezed
    fd = forward_dynamics(state, tau)
    model = system.model
    data = model.createData()
    pin.forwardKinematics(model, data, state.q)
    e = system.fmodel.deflections(state.q)
    assert np.max(np.abs(e)) > 1e-4  # 10 N on 5-19 kN/m springs
    for s, e_j in zip(system.fmodel.springs, e, strict=True):
        arm = 0 if s.joint.startswith("arm1_") else 1
        force_on_arm = -fd.f_h[arm][:3]  # reaction of the object on hand i
        axis = data.oMi[model.getJointId(s.joint)].rotation @ _AXES[s.axis]
        np.testing.assert_allclose(e_j, axis @ force_on_arm / s.stiffness, rtol=1e-4, atol=1e-12)


def test_squeeze_internal_force(squeezed):
    """f_r equals the commanded squeeze in x, y and yaw (the joints' directions)."""
    _, state, tau, f_d = squeezed
    fd = forward_dynamics(state, tau)
    force = np.linalg.norm(f_d[:3])
    idx = [0, 1, 5]
    np.testing.assert_allclose(fd.f_r[idx], f_d[idx], atol=0.01 * force)
    # Hand 1 pushes the object along its x axis, hand 2 the opposite way.
    x_obj = f_d[:3] / force
    assert fd.f_h[0][:3] @ x_obj > 0.99 * force
    assert fd.f_h[1][:3] @ x_obj < -0.99 * force


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"tau": np.zeros(5)}, "tau"),
        ({"tau": np.full(6, np.nan)}, "tau"),
        ({"servo_gain": -np.ones(6)}, "servo_gain"),
        ({"servo_gain": np.ones(7)}, "servo_gain"),
        ({"velocity_command": np.zeros(6)}, "velocity_command"),
        ({"servo_gain": np.ones(6), "velocity_command": [np.inf] * 6}, "velocity_command"),
    ],
)
def test_semi_implicit_step_validates_its_inputs(adam, kwargs, field):
    integ = SemiImplicitEuler(adam, 1e-3)
    state = SystemState(adam)
    q0 = state.q.copy()
    with pytest.raises(InvalidInputError) as info:
        integ.step(state, **kwargs)
    assert info.value.field == field
    np.testing.assert_array_equal(state.q, q0)  # nothing happened


def test_step_refuses_a_state_of_another_system(adam, ur5_pair):
    for integ in (SemiImplicitEuler(adam, 1e-3), integrator.RK4(adam, 1e-3)):
        with pytest.raises(InvalidInputError) as info:
            integ.step(SystemState(ur5_pair))
        assert info.value.field == "state"


def test_revolute_and_prismatic_joints_integrate_by_adding(adam, ur5_pair):
    """Where every joint is revolute or prismatic the step adds ``dq`` itself: pin.integrate's
    sums, bit for bit (checked over random configurations and step sizes)."""
    rng = np.random.default_rng(11)
    for system in (adam, ur5_pair):
        assert SemiImplicitEuler(system, 1e-3)._vector_space
        model = system.model
        for _ in range(200):
            q = pin.randomConfiguration(model)
            dq = rng.standard_normal(model.nv) * 10.0 ** rng.integers(-8, 1)
            np.testing.assert_array_equal(q + dq, pin.integrate(model, q, dq))
