"""The compliant grasp's physics (flexarm.contact): patch law, free-object dynamics, energy.

Independent checks: the generalised contact force against a central finite
difference of the patch energy on the manifold (``pin.integrate``); energy
conservation with RK4 when nothing dissipates; the Coulomb bound and the
unilateral normal checked on every step of sliding runs; an opened contact's
object in free fall (its acceleration is gravity).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexarm import InvalidInputError
from flexarm.contact import (
    CompliantEuler,
    CompliantRK4,
    CompliantState,
    CompliantSystem,
    ContactParameters,
    ContactPatch,
    held_state,
    patch_wrench,
    slide_anchor,
)
from flexarm.control.scenario.servo import VelocityServo
from flexarm.dynamics import forward_dynamics
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

G = 9.81


@pytest.fixture(scope="module")
def rigid_rest(adam):
    """The rigid pair at rest and its hand wrenches (weight shared, no squeeze)."""
    state = SystemState(adam, closed_chain_equilibrium(adam).q)
    return state, forward_dynamics(state, np.zeros(6)).f_h


def squeezed(adam, rigid_rest, params, squeeze, seed=None, v_scale=0.0):
    """A compliant state holding the rigid wrenches plus a squeeze [N] along the line."""
    rs, f_h = rigid_rest
    cs = CompliantSystem(adam, params)
    x_a = rs.transform_object_to_world[0].rotation[:, 0]
    f_h = f_h.copy()
    f_h[0, :3] += squeeze * x_a
    f_h[1, :3] -= squeeze * x_a
    st = held_state(cs, rs, f_h)
    if seed is not None:
        v = st.v.copy()
        v[: cs.n_arm_v] += v_scale * np.random.default_rng(seed).standard_normal(cs.n_arm_v)
        st.update(st.q, v)
    return cs, st, f_h


def holding_torque(st: CompliantState) -> np.ndarray:
    """Joint torques balancing gravity, springs and contacts at ``st`` (v ignored)."""
    arms = st.csystem.arms
    f = -st.nle + st.contact_forces().generalized
    f[arms.e_idx_v] += arms.elastic_force(st.q[arms.e_idx_q] - arms.e_rest)
    return -f[arms.theta_idx_v]


def theta_q(cs: CompliantSystem) -> np.ndarray:
    th = set(cs.arms.theta_idx_v.tolist())
    return np.array(
        [
            cs.model.joints[j].idx_q
            for j in range(1, cs.model.njoints)
            if cs.model.joints[j].idx_v in th
        ]
    )


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("friction_coefficient", {"friction_coefficient": -0.1}),
        ("normal_stiffness", {"normal_stiffness": 0.0}),
        ("normal_stiffness", {"normal_stiffness": -1e4}),
        ("tangential_stiffness", {"tangential_stiffness": 0.0}),
        ("patch_radius", {"patch_radius": 0.0}),
        ("patch_radius", {"patch_radius": -0.01}),
        ("velocity_band", {"velocity_band": 0.0}),
        ("normal_damping", {"normal_damping": -1.0}),
        ("friction_model", {"friction_model": "viscous"}),
    ],
)
def test_bad_contact_parameters_name_the_field(field, kwargs):
    with pytest.raises(InvalidInputError) as info:
        ContactParameters(**kwargs)
    assert info.value.field == field


def test_bad_grasp_options_are_refused(adam):
    with pytest.raises(InvalidInputError) as info:
        ContactPatch(np.zeros(3), np.zeros(3), pin.SE3.Identity())
    assert info.value.field == "normal_in_object"
    # The grasp model is chosen with the plant of a run (the system has none).
    from flexarm.control import run_experiment
    from flexarm.control.scenario.compliant import CompliantGrasp

    with pytest.raises(InvalidInputError) as info:
        run_experiment(adam, "paper", plant="soft")
    assert info.value.field == "plant"
    with pytest.raises(InvalidInputError) as info:
        CompliantGrasp(contact="soft")
    assert info.value.field == "contact"


# ------------------------------------------------------------------ the patch law
def test_patch_law_pushes_never_pulls_and_respects_the_cone():
    p = ContactParameters()
    rng = np.random.default_rng(1)
    for _ in range(500):
        d = rng.normal(scale=[2e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2])
        d_dot = rng.normal(scale=[0.2, 0.1, 0.1, 1.0, 1.0, 1.0])
        pw = patch_wrench(p, d, d_dot, np.zeros(6))
        assert pw.normal_force >= 0.0
        if d[0] <= 0.0:  # separated: no force at all
            assert not pw.closed and not np.any(pw.wrench)
        mu_n = p.friction_coefficient * pw.normal_force
        assert np.linalg.norm(pw.wrench[1:3]) <= mu_n * (1 + 1e-12)
        assert abs(pw.wrench[3]) <= mu_n * p.torsional_radius * (1 + 1e-12)


def test_regularized_law_is_coulomb_outside_the_band():
    p = ContactParameters(friction_model="regularized")
    d = np.array([1e-3, 0, 0, 0, 0, 0])
    for speed in (2e-3, 0.1, 3.0):  # outside the band: exactly mu N, along the slip
        pw = patch_wrench(p, d, np.array([0, speed, 0, 0, 0, 0]), np.zeros(6))
        np.testing.assert_allclose(pw.wrench[1], 0.2 * pw.normal_force, rtol=1e-12)
    inside = patch_wrench(p, d, np.array([0, 5e-4, 0, 0, 0, 0]), np.zeros(6))
    np.testing.assert_allclose(inside.wrench[1], 0.5 * 0.2 * inside.normal_force, rtol=1e-12)


def test_anchor_slides_only_at_the_coulomb_limit():
    p = ContactParameters()
    f_n = 10.0
    d = np.array([f_n / p.normal_stiffness, 0.0, 0.0, 0, 0, 0])
    inside = d.copy()
    inside[1] = 0.9 * p.friction_coefficient * f_n / p.tangential_stiffness
    a, slid = slide_anchor(p, inside, np.zeros(6), f_n)
    assert not slid and not np.any(a)
    outside = d.copy()
    outside[1] = 3.0 * p.friction_coefficient * f_n / p.tangential_stiffness
    a, slid = slide_anchor(p, outside, np.zeros(6), f_n)
    assert slid
    np.testing.assert_allclose(
        p.tangential_stiffness * (outside[1] - a[1]), p.friction_coefficient * f_n, rtol=1e-12
    )


# ------------------------------------------------------------------ dynamics
def test_contact_force_is_minus_the_gradient_of_the_patch_energy(adam, rigid_rest):
    """Finite differences of the patch energy on the manifold (no damping, no velocity)."""
    params = ContactParameters(normal_damping=0.0, tangential_damping=0.0, friction_coefficient=5.0)
    cs, st, _ = squeezed(adam, rigid_rest, params, 12.0)
    probe = CompliantState(cs, st.q, np.zeros(cs.nv), st.anchor)
    gen = probe.contact_forces().generalized
    h = 1e-7
    fd = np.empty(cs.nv)
    for k in range(cs.nv):
        e = np.zeros(cs.nv)
        e[k] = h
        energies = []
        for sign in (1.0, -1.0):
            probe.update(pin.integrate(cs.model, st.q, sign * e), np.zeros(cs.nv))
            energies.append(probe.contact_energy())
        fd[k] = -(energies[0] - energies[1]) / (2 * h)
    np.testing.assert_allclose(gen, fd, atol=1e-5 * np.abs(gen).max())


def test_held_state_carries_the_given_wrenches(adam, rigid_rest):
    _, st, f_h = squeezed(adam, rigid_rest, ContactParameters(), 15.0)
    cf = st.contact_forces()
    np.testing.assert_allclose(cf.f_h[:, :3], f_h[:, :3], atol=1e-9)
    np.testing.assert_allclose(cf.normal_force, 15.0, rtol=1e-9)
    assert cf.stick.all()


def test_energy_is_conserved_without_damping_and_slip(adam, rigid_rest):
    """RK4, 1 ms, 2 s; joints on conservative springs; contacts closed and sticking."""
    params = ContactParameters(normal_damping=0.0, tangential_damping=0.0, friction_coefficient=5.0)
    cs, st, _ = squeezed(adam, rigid_rest, params, 12.0, seed=3, v_scale=0.01)
    tau0, th_q, k_j = holding_torque(st), theta_q(cs), 300.0
    th0 = st.q[th_q].copy()

    def torque(s):
        return tau0 - k_j * (s.q[th_q] - th0)

    def energy(s):
        dth = s.q[th_q] - th0
        return s.energy() - tau0 @ s.q[th_q] + 0.5 * k_j * dth @ dth

    scale = (
        0.5 * st.v @ st.M @ st.v + st.contact_energy() + cs.arms.spring_energy(st.q[: cs.n_arm_q])
    )
    e0 = energy(st)
    integ = CompliantRK4(cs, 1e-3, damping=False)
    energies, patch = [], []
    for _ in range(2000):
        integ.step(st, torque)
        cf = st.contact_forces()
        assert cf.closed.all() and cf.stick.all()
        energies.append(energy(st))
        patch.append(st.contact_energy())
    assert np.ptp(patch) > 1e-3 * patch[0]  # the patches did work
    assert np.max(np.abs(np.array(energies) - e0)) < 1e-3 * scale


def test_energy_only_falls_while_sliding(adam, rigid_rest):
    params = ContactParameters(normal_damping=0.0, tangential_damping=0.0)
    cs, st, _ = squeezed(adam, rigid_rest, params, 8.0)  # below the holding squeeze
    tau0, th_q, k_j = holding_torque(st), theta_q(cs), 300.0
    th0 = st.q[th_q].copy()

    def energy(s):
        dth = s.q[th_q] - th0
        return s.energy() - tau0 @ s.q[th_q] + 0.5 * k_j * dth @ dth

    integ = CompliantRK4(cs, 1e-3, damping=False)
    e = [energy(st)]
    slid = False
    for _ in range(150):
        integ.step(st, lambda s: tau0 - k_j * (s.q[th_q] - th0))
        e.append(energy(st))
        slid |= not st.contact_forces().stick.any()
    assert slid
    assert np.all(np.diff(e) < 1e-9)
    assert e[0] - e[-1] > 1e-3  # friction dissipated


@pytest.mark.parametrize("model", ["elasto-plastic", "regularized"])
def test_sliding_friction_is_bounded_and_normal_force_never_negative(adam, rigid_rest, model):
    params = ContactParameters(friction_model=model)
    cs, st, _ = squeezed(adam, rigid_rest, params, 9.0)
    gain = VelocityServo.adam().gain
    integ = CompliantEuler(cs, 1e-3)
    band = params.velocity_band
    for _ in range(150):
        integ.step(st, holding_torque(st), servo_gain=gain)
        cf = st.contact_forces()
        assert np.all(cf.normal_force >= 0.0)
        for i in range(2):
            f_t = np.linalg.norm(cf.patch_wrench[i, 1:3])
            limit = params.friction_coefficient * cf.normal_force[i]
            assert f_t <= limit * (1 + 1e-9)
            if model == "regularized" and np.linalg.norm(st.d_dot[i, 1:3]) > band:
                np.testing.assert_allclose(f_t, limit, rtol=1e-9)
    assert (
        st.transform_object_to_world.translation[2]
        < rigid_rest[0].transform_object_to_world[0].translation[2] - 1e-3
    )  # it slid down


def test_separating_hands_open_with_zero_force_and_the_box_falls_freely(adam, rigid_rest):
    cs, st, _ = squeezed(adam, rigid_rest, ContactParameters(), 10.0)
    rs = rigid_rest[0]
    gain = VelocityServo.adam().gain
    command = np.zeros(cs.arms.n_theta)
    for i, arm in enumerate(adam.arms):
        J = rs.J_hand[i][:3][:, arm.theta_idx_v]
        normal = st.transform_object_to_world.rotation @ cs.patches[i].normal_in_object
        cols = np.searchsorted(adam.fmodel.theta_idx_v, arm.theta_idx_v)
        command[cols] = np.linalg.pinv(J) @ (-0.1 * normal)  # hand moves out of the face
    integ = CompliantEuler(cs, 1e-3)
    for _ in range(100):
        integ.step(st, servo_gain=gain, velocity_command=command)
    cf = st.contact_forces()
    assert not cf.closed.any()
    assert not np.any(cf.patch_wrench) and not np.any(cf.normal_force) and not np.any(cf.f_h)
    v0 = st.transform_object_to_world.rotation @ st.v[-6:-3]  # world velocity
    integ.step(st, servo_gain=gain, velocity_command=command)
    acc = (st.transform_object_to_world.rotation @ st.v[-6:-3] - v0) / 1e-3
    np.testing.assert_allclose(acc, [0.0, 0.0, -G], atol=1e-3)


def test_the_urdf_joint_friction_acts_on_the_compliant_arms():
    """The xArm7 example's joints (damping and 1 N m Coulomb friction) on the compliant grasp.

    From joint rates 50 bands outside the tanh band, the friction's effect on the rates
    (the run with joint dynamics minus the same arms without) over t = 0.2 ms is Newton's
    impulse :math:`t M^{-1} \\tau_f(v_0)`, to first order in t (its next term, measured 2.5 %
    here and growing with t: 5 %). Euler (friction linearised about v, implicit) and RK4
    (explicit) give the same effect: their own O(dt) error is common to both runs (1 %).
    """
    import dataclasses
    from pathlib import Path

    from flexarm.control.config import build_pair, load_config

    config = load_config(Path(__file__).resolve().parents[1] / "examples" / "xarm7_friction.toml")
    ends, t, dt = {}, 2e-4, 1e-5
    for friction in (True, False):
        system = build_pair(dataclasses.replace(config, joint_dynamics=friction)).system
        th = system.fmodel.theta_idx_v
        rigid = SystemState(system, closed_chain_equilibrium(system).q)
        cs = CompliantSystem(system, ContactParameters(friction_coefficient=5.0))
        assert (cs.arms.joint_dynamics is not None) == friction
        for scheme in (CompliantEuler, CompliantRK4):
            st = held_state(cs, rigid, forward_dynamics(rigid, np.zeros(th.size)).f_h)
            v = st.v.copy()
            v[th] = 0.05  # [rad/s]
            st.update(st.q, v)
            if friction:
                force = np.zeros(cs.nv)
                force[th] = cs.arms.joint_dynamics.torque(v[th])
                impulse = t * np.linalg.solve(st.M, force)[th]  # [rad/s]
            step = scheme(cs, dt)
            for _ in range(round(t / dt)):
                step.step(st)
            ends[friction, scheme] = st.v[th].copy()
    scale = np.abs(impulse).max()
    effect = {s: ends[True, s] - ends[False, s] for s in (CompliantEuler, CompliantRK4)}
    np.testing.assert_allclose(effect[CompliantRK4], impulse, rtol=0, atol=0.05 * scale)
    np.testing.assert_allclose(effect[CompliantEuler], effect[CompliantRK4], atol=0.01 * scale)
