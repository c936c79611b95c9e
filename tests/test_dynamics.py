"""Closed-chain forward dynamics (eqs. 19-23) against an independent formulation.

The reference (:class:`flexarm.reference.FreeFlyerReference`) models the object
as a free-flyer welded to both hands by two ``pin.RigidConstraintModel`` 6D
constraints and solves with ``pin.constraintDynamics``: none of flexarm's KKT
path (half-object bodies, virtual sticks, ProxSuite) is involved. Two systems:
the ADAM default (planar arms, 6D weld of rank 4) and a pair of flexible UR5s
(spatial arms, full-rank weld).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pinocchio as pin
import proxsuite
import pytest
import scipy.linalg

from flexarm import FlexarmError, GraspError, InvalidInputError, SingularityError
from flexarm.adam.arm import adam_arm_armature, adam_flexible_urdf
from flexarm.adam.params import PARAMS, Param
from flexarm.adam.system import adam_system
from flexarm.constraint import grasp_constraint
from flexarm.cooperative import DIRECTIONS, CooperativeSystem
from flexarm.dynamics import (
    build_forward_dynamics_kkt,
    forward_dynamics,
    generalized_force,
    projected_dynamics,
)
from flexarm.integrator import project_to_constraint
from flexarm.kkt import KKTSolver
from flexarm.reference import FreeFlyerReference
from flexarm.state import SystemState

N_STATES = 20
#: Directions in which a planar ADAM pair determines the internal force: it cannot
#: rotate its hands about in-plane axes, so the rx and ry rows of A are zero.
ADAM_DETERMINED = [DIRECTIONS.index(d) for d in ("x", "y", "z", "rz")]
ALL = list(range(6))


def random_states(system, n, seed, joint_noise, deflection, speed, torque):
    """``n`` random closed states ``(q, v, tau)`` near ``system.q0``.

    ``q``: joint angles perturbed by ``joint_noise`` [rad], deflections of size
    ``deflection`` [m], then projected onto c(q) = 0; ``v``: random in the null
    space of A (computed here with SciPy), scaled to ``speed``; ``tau``: random
    joint torques of size ``torque`` [N m].
    """
    rng = np.random.default_rng(seed)
    fm = system.fmodel
    state = SystemState(system)
    out = []
    for _ in range(n):
        q = system.q0.copy()
        q[fm.theta_idx_v] += joint_noise * rng.standard_normal(fm.n_theta)
        q[fm.e_idx_q] = deflection * rng.standard_normal(fm.n_e)
        state.update(q, np.zeros(system.nv))
        project_to_constraint(state)
        basis = scipy.linalg.null_space(grasp_constraint(state).A)
        v = basis @ rng.standard_normal(basis.shape[1])
        v *= speed / np.max(np.abs(v))
        tau = torque * rng.standard_normal(fm.n_theta)
        out.append((state.q.copy(), v, tau))
    return out


CASES = {
    # (fixture, noise [rad], deflection [m], speed [rad/s], torque [N m], f_r directions)
    "adam": ("adam", 0.1, 3e-3, 0.5, 2.0, ADAM_DETERMINED),
    "ur5": ("ur5_pair", 0.1, 3e-3, 0.5, 20.0, ALL),
    # flexible joints 2, 4, 6 on both ADAM arms, beam links (their tips tilt: full rank)
    "joints": ("joint_pair", 0.1, 3e-3, 0.5, 2.0, ALL),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    name, noise, defl, speed, torque, dirs = CASES[request.param]
    system = request.getfixturevalue(name)
    states = random_states(system, N_STATES, 1234, noise, defl, speed, torque)
    return request.param, system, FreeFlyerReference(system), states, dirs


@pytest.fixture(scope="module")
def adam_state(adam):
    return SystemState(adam)


# ------------------------------------------------------------------ cross-check
def test_ur5_weld_has_full_rank(ur5_pair):
    state = SystemState(ur5_pair)
    A = grasp_constraint(state).A
    assert A.shape == (6, ur5_pair.nv)
    assert np.linalg.matrix_rank(A) == 6
    # The posture is well conditioned: each arm's joint Jacobian of its hand.
    for i, arm in enumerate(ur5_pair.arms):
        s = np.linalg.svd(state.J_hand[i][:, arm.theta_idx_v], compute_uv=False)
        assert s[-1] > 0.1 and s[0] / s[-1] < 20.0


def test_adam_weld_has_rank_four(adam, adam_state):
    A = grasp_constraint(adam_state).A
    assert np.linalg.matrix_rank(A) == 4
    np.testing.assert_array_equal(A[[3, 4]], 0.0)  # rx, ry rows


def test_matches_free_flyer_reference(case):
    """Arm accelerations and internal force agree with pin.constraintDynamics."""
    name, system, ref, states, dirs = case
    state = SystemState(system)
    solver = KKTSolver()
    rank = 4 if name == "adam" else 6
    for q, v, tau in states:
        state.update(q, v)
        fd = forward_dynamics(state, tau, solver)
        r = ref.forward_dynamics(q, v, tau)
        scale = np.max(np.abs(r.ddq))
        np.testing.assert_allclose(fd.ddq, r.ddq, rtol=1e-6, atol=1e-6 * scale)
        assert fd.rank == rank
        # Eq. (5) from the two weld forces of the reference.
        f_r_ref = 0.5 * (r.f_b[0] - r.f_b[1])
        f_scale = np.max(np.abs(f_r_ref[dirs]))
        np.testing.assert_allclose(fd.f_r[dirs], f_r_ref[dirs], rtol=1e-6, atol=1e-6 * f_scale)
        # The net wrench is the object's Newton-Euler wrench: determined in all six.
        f_a_ref = r.f_b[0] + r.f_b[1]
        np.testing.assert_allclose(fd.f_a, f_a_ref, rtol=1e-6, atol=1e-6 * f_scale)
        # Each hand's wrench (all six components for the full-rank UR5 pair).
        np.testing.assert_allclose(fd.f_b[:, dirs], r.f_b[:, dirs], rtol=1e-6, atol=1e-6 * f_scale)


def test_object_acceleration_matches_reference(case):
    """The object frames' accelerations equal the free-flyer's (both frames)."""
    _, system, ref, states, _ = case
    state = SystemState(system)
    for q, v, tau in states[:5]:
        state.update(q, v)
        fd = forward_dynamics(state, tau)
        r = ref.forward_dynamics(q, v, tau)
        # Free-flyer acceleration (LOCAL, spatial) -> classical, world-aligned.
        model, data = ref.model, ref.data
        qf, vf = ref.configuration(q, v)
        ddqf = np.concatenate([r.ddq, r.ddq_object])
        pin.forwardKinematics(model, data, qf, vf, ddqf)
        R = data.oMi[ref.object_joint].rotation
        a = pin.getClassicalAcceleration(model, data, ref.object_joint, pin.LOCAL)
        expected = np.concatenate([R @ a.linear, R @ a.angular])
        for i in range(2):
            acc = state.J_object[i] @ fd.ddq + state.bias_object[i]
            np.testing.assert_allclose(acc, expected, atol=1e-6 * np.max(np.abs(expected)))


# ------------------------------------------------------------ constraint terms
def test_residual_at_every_call(case):
    """A q'' + A' q' = 0 to 1e-9 on every state (reported and recomputed)."""
    _, system, _, states, _ = case
    state = SystemState(system)
    for q, v, tau in states:
        state.update(q, v)
        fd = forward_dynamics(state, tau)
        con = grasp_constraint(state)
        assert fd.residual < 1e-9
        assert np.max(np.abs(con.A @ fd.ddq + con.drift)) < 1e-9


def test_drift_matches_finite_difference(case):
    """A' q' equals d/dt [A(q(t)) v] along q(t) = q (+) t v (v constant)."""
    _, system, _, states, _ = case
    model = system.model
    state, plus, minus = SystemState(system), SystemState(system), SystemState(system)
    h = 1e-6
    for q, v, _ in states[:10]:
        rng = np.random.default_rng(7)
        v = v + 0.2 * rng.standard_normal(system.nv)  # off the constraint too
        state.update(q, v)
        drift = grasp_constraint(state).drift
        plus.update(pin.integrate(model, q, h * v), v)
        minus.update(pin.integrate(model, q, -h * v), v)
        fd = (grasp_constraint(plus).A @ v - grasp_constraint(minus).A @ v) / (2 * h)
        np.testing.assert_allclose(drift, fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))


def test_projected_dynamics_matches_kkt(case):
    """Eq. (23) gives the KKT's accelerations and, in determined directions, f_r."""
    _, system, _, states, dirs = case
    state = SystemState(system)
    sel = list(system.constrained_idx)
    for q, v, tau in states[:10]:
        state.update(q, v)
        fd = forward_dynamics(state, tau)
        pd = projected_dynamics(state)
        f = generalized_force(state, tau)
        ddq = pd.acceleration(f)
        np.testing.assert_allclose(ddq, fd.ddq, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd.ddq)))
        f_r = np.zeros(6)
        f_r[sel] = pd.internal_force(f)
        scale = np.max(np.abs(fd.f_r))
        np.testing.assert_allclose(f_r[dirs], fd.f_r[dirs], rtol=1e-6, atol=1e-6 * scale)
        # eta removes the constraint force: M q'' = eta f - A^T Lc A'q'.
        lhs = state.M @ fd.ddq + pd.A.T @ (pd.constraint_inertia @ pd.drift)
        np.testing.assert_allclose(lhs, pd.eta @ f, atol=1e-6 * np.max(np.abs(f)))


# ------------------------------------------------------- rank-deficient + drift
def test_rank_deficient_drifted_state_solves(adam):
    """ADAM's rank-4 weld off the constraint manifold, with Baumgarte gains."""
    fm = adam.fmodel
    rng = np.random.default_rng(5)
    q = adam.q0.copy()
    q[fm.theta_idx_v] += 5e-5 * rng.standard_normal(fm.n_theta)
    q[fm.e_idx_q] += 5e-5 * rng.standard_normal(fm.n_e)
    v = 0.3 * rng.standard_normal(adam.nv)  # not in the null space of A either
    state = SystemState(adam, q, v)
    con = grasp_constraint(state)
    closure = np.linalg.norm(con.error[:3])
    assert 3e-5 < closure < 1e-3  # of the order of 1e-4 m
    gains = (20.0, 100.0)
    tau = rng.standard_normal(fm.n_theta)
    fd = forward_dynamics(state, tau, KKTSolver(), baumgarte=gains)  # no SolverError
    assert fd.rank == 4
    assert np.isfinite(fd.ddq).all() and np.isfinite(fd.f_r).all()
    # The stabilised constraint holds in the range of A (computed here by SVD).
    b = -con.drift - gains[0] * con.velocity_error - gains[1] * con.error
    U, s, _ = np.linalg.svd(con.A)
    Ur = U[:, s > 1e-9 * s[0]]
    assert Ur.shape[1] == 4
    assert np.max(np.abs(Ur.T @ (con.A @ fd.ddq - b))) < 1e-9
    assert fd.kkt.primal_residual < 1e-9
    # A drifted ADAM state keeps b in the range of A: the rx, ry rows of A and of
    # the closure error are identically zero (all rotations are about z), so the
    # raw rows are consistent too and ProxSuite solves them as they are.
    assert fd.kkt.inconsistency < 1e-12
    kkt = build_forward_dynamics_kkt(state, tau, baumgarte=gains)
    qp = proxsuite.proxqp.dense.QP(adam.nv, 6, 0)
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.init(kkt.H, kkt.g, kkt.A, kkt.b, None, None, None)
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    np.testing.assert_allclose(qp.results.x, fd.ddq, atol=1e-8 * np.max(np.abs(fd.ddq)))


# ------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "which, make",
    [
        ("q", lambda s: np.zeros(s.nq + 1)),
        ("q", lambda s: np.full(s.nq, np.nan)),
        ("q", lambda s: np.where(np.arange(s.nq) == 2, np.inf, s.q0)),
        ("q", lambda s: np.zeros((2, s.nq))),
        ("q", lambda s: "not a vector"),
        ("v", lambda s: np.zeros(s.nv - 1)),
        ("v", lambda s: np.where(np.arange(s.nv) == 0, np.nan, 0.0)),
    ],
)
def test_bad_state_raises(adam, which, make):
    state = SystemState(adam)
    q, v = adam.q0, np.zeros(adam.nv)
    bad = make(adam)
    with pytest.raises(InvalidInputError) as info:
        state.update(bad, v) if which == "q" else state.update(q, bad)
    assert isinstance(info.value, FlexarmError)
    assert info.value.field == which


@pytest.mark.parametrize(
    "make",
    [
        lambda n: np.zeros(n + 1),
        lambda n: np.zeros(n - 1),
        lambda n: np.where(np.arange(n) == 1, np.nan, 0.0),
        lambda n: np.full(n, -np.inf),
        lambda n: None,
    ],
)
def test_bad_torque_raises(adam, adam_state, make):
    with pytest.raises(InvalidInputError) as info:
        forward_dynamics(adam_state, make(adam.fmodel.n_theta))
    assert info.value.field == "tau"


def test_grasp_that_does_not_close(adam):
    """q0 with arm 1's wrist turned by 0.3 rad: hand 3 cm and 0.3 rad off."""
    delta = 0.3
    q0 = adam.q0.copy()
    wrist = adam.model.joints[adam.model.getJointId("arm1_joint6")].idx_q
    q0[wrist] += delta
    urdf = adam_flexible_urdf()
    bases = [pin.SE3(np.eye(3), np.asarray(p, float)) for p in PARAMS.value("base_positions")]
    armature = {**adam_arm_armature(PARAMS, "arm1_"), **adam_arm_armature(PARAMS, "arm2_")}
    with pytest.raises(GraspError) as info:
        CooperativeSystem(
            [urdf, urdf], bases, ("grasp", "grasp"), adam.object, q0, armature=armature
        )
    # The grasp frame is hand_length from the wrist axis: a chord of the turn.
    lh = PARAMS.value("hand_length")
    pos = 2.0 * lh * np.sin(delta / 2)
    assert 0.02 < pos < 0.05
    err = info.value
    np.testing.assert_allclose(err.position_error, pos, rtol=1e-9)
    np.testing.assert_allclose(err.rotation_error, delta, rtol=1e-9)
    msg = str(err)
    numbers = [float(x) for x in re.findall(r"([-+]?\d+\.\d+e[-+]\d+)", msg)]
    assert " m " in msg and " rad " in msg
    assert any(np.isclose(x, pos, rtol=1e-3) for x in numbers), msg
    assert any(np.isclose(x, delta, rtol=1e-3) for x in numbers), msg


def _stretched_adam(**kwargs) -> CooperativeSystem:
    """The ADAM pair with both arms stretched along +x (all joints at 0).

    Built as :func:`flexarm.adam.system.adam_system` builds the default: the
    object frame midway between the hands, x from hand 1 to hand 2, z up.
    """
    urdf = adam_flexible_urdf()
    bases = [pin.SE3(np.eye(3), np.asarray(p, float)) for p in PARAMS.value("base_positions")]
    armature = {**adam_arm_armature(PARAMS, "arm1_"), **adam_arm_armature(PARAMS, "arm2_")}
    default = adam_system()
    q0 = default.fmodel.neutral()  # joints at 0: both arms stretched
    data = default.model.createData()
    pin.framesForwardKinematics(default.model, data, q0)
    h1, h2 = (data.oMf[default.model.getFrameId(f"arm{i}_grasp")] for i in (1, 2))
    x = (h2.translation - h1.translation) / np.linalg.norm(h2.translation - h1.translation)
    z = np.array([0.0, 0.0, 1.0])
    placement = pin.SE3(
        np.column_stack([x, np.cross(z, x), z]), 0.5 * (h1.translation + h2.translation)
    )
    obj = dataclasses.replace(
        default.object,
        placement=placement,
        grasp_placements=(placement.inverse() * h1, placement.inverse() * h2),
    )
    return CooperativeSystem(
        [urdf, urdf], bases, ("grasp", "grasp"), obj, q0, armature=armature, **kwargs
    )


def test_singular_posture_is_rejected():
    """Both ADAM arms stretched: each arm's planar joint Jacobian loses rank."""
    params = dataclasses.replace(
        PARAMS, posture_arm1=Param((0.0, 0.0, 0.0), "rad", "test: stretched arms")
    )
    with pytest.raises(SingularityError, match="singular") as info:
        adam_system(params)
    assert isinstance(info.value, FlexarmError)
    with pytest.raises(SingularityError):
        _stretched_adam()


def test_forward_dynamics_at_singular_posture():
    """Accepted on request (tiny threshold), the singular posture still solves right.

    The closed chain's constraint keeps rank 4 there (the object frame is off
    each arm's line), so the KKT solve stays well posed: the answer must be
    finite and agree with the free-flyer reference.
    """
    system = _stretched_adam(singular_threshold=1e-300)
    state = SystemState(system)
    for i, arm in enumerate(system.arms):
        planar = state.J_hand[i][np.ix_([0, 1, 5], arm.theta_idx_v)]
        s = np.linalg.svd(planar, compute_uv=False)
        assert s[-1] < 1e-12 * s[0]  # the arm's own Jacobian is singular
    rng = np.random.default_rng(11)
    tau = rng.standard_normal(system.fmodel.n_theta)
    fd = forward_dynamics(state, tau)
    assert np.isfinite(fd.ddq).all() and np.isfinite(fd.f_r).all()
    assert fd.rank == 4 and fd.residual < 1e-9
    r = FreeFlyerReference(system).forward_dynamics(state.q, state.v, tau)
    np.testing.assert_allclose(fd.ddq, r.ddq, atol=1e-6 * np.max(np.abs(r.ddq)))
    f_r_ref = 0.5 * (r.f_b[0] - r.f_b[1])
    np.testing.assert_allclose(
        fd.f_r[ADAM_DETERMINED], f_r_ref[ADAM_DETERMINED], atol=1e-6 * np.max(np.abs(f_r_ref))
    )


def test_constrained_mass_matrix_is_eta_m_and_keeps_admissible_kinetic_energy(case):
    """eta M = M - A^T Lc A: symmetric, equal to eta @ M, kills M^-1 A^T, keeps v^T M v on A v = 0."""
    _, system, _, states, _ = case
    state = SystemState(system)
    rng = np.random.default_rng(11)
    for q, v, _ in states[:5]:
        state.update(q, v)
        pd = projected_dynamics(state)
        Mc = pd.constrained_mass_matrix
        scale = np.max(np.abs(state.M))
        np.testing.assert_allclose(Mc, Mc.T, atol=1e-10 * scale)
        np.testing.assert_allclose(Mc, pd.eta @ state.M, atol=1e-9 * scale)
        np.testing.assert_allclose(Mc @ (pd.M_inv @ pd.A.T), 0.0, atol=1e-9 * scale)
        null = np.linalg.svd(pd.A)[2][np.linalg.matrix_rank(pd.A) :].T
        w = null @ rng.normal(size=null.shape[1])
        np.testing.assert_allclose(w @ Mc @ w, w @ state.M @ w, rtol=1e-9)
        assert np.linalg.eigvalsh(Mc)[0] > -1e-9 * scale
