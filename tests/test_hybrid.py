"""The symmetric hybrid controller, the velocity servos and the quintic (eqs. 24-30).

Expected values are computed independently of the code under test: the servo
gain from the parameter file's G_r, K_sp, K_sv; the quintic by finite
differences; the controller's task forces from the closed-chain solver's f_r
and from the free-flyer formulation of :mod:`flexarm.reference` (Pinocchio's
``constraintDynamics``); the command's dependence on S from eqs. (27)-(29)
with NumPy's pseudo-inverse; the paper's steady state from a static solve of
the closed chain (no time integration).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from flexarm import FlexarmError, InvalidInputError, SingularityError
from flexarm.adam.params import PARAMS
from flexarm.adam.system import adam_system
from flexarm.constraint import grasp_constraint
from flexarm.control import (
    Experiment,
    QuinticTrajectory,
    SymmetricHybridController,
    VelocityServo,
)
from flexarm.dynamics import forward_dynamics, generalized_force, hand_wrenches
from flexarm.reference import FreeFlyerReference
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium
from flexarm.workspace import workspace_position

EXP = Experiment()
#: The paper's selection: absolute pose position-controlled, internal force/moment force-controlled.
SEL_PAPER = np.array(EXP.selection, dtype=float)
SEL_SWAPPED = 1.0 - SEL_PAPER
#: In-plane task components of the planar ADAM pair within a 6-block: x, y, rz.
PLANAR = np.array([0, 1, 5])


@pytest.fixture(scope="module")
def pair():
    return adam_system()


@pytest.fixture(scope="module")
def servo():
    return VelocityServo.adam()


@pytest.fixture(scope="module")
def q_rest(pair):
    """The closed-chain gravity equilibrium at the posture of the parameter file."""
    return closed_chain_equilibrium(pair).q


def controller(pair, servo, **overrides) -> SymmetricHybridController:
    kwargs = dict(
        servo_gain=servo.gain,
        selection=SEL_PAPER,
        K_zp=EXP.K_zp,
        K_hp=EXP.K_hp,
        control_period=EXP.control_period,
    )
    kwargs.update(overrides)
    return SymmetricHybridController(pair, **kwargs)


def object_frame(R, wrench) -> np.ndarray:
    """A world-aligned wrench expressed in the object frame."""
    return np.concatenate([R.T @ wrench[:3], R.T @ wrench[3:]])


def desired_internal() -> np.ndarray:
    h_d = np.zeros(12)
    h_d[6] = EXP.internal_force
    h_d[11] = EXP.internal_moment
    return h_d


# --------------------------------------------------------------- velocity servo
def _param(name) -> np.ndarray:
    return np.tile(np.asarray(PARAMS.value(name), float), 2)


def test_servo_gain_is_gear_ratio_squared_times_Ksp_Ksv(servo):
    G_r, K_sp, K_sv = _param("gear_ratio"), _param("servo_gain_Ksp"), _param("servo_gain_Ksv")
    Lam = np.array([g * g * p * v for g, p, v in zip(G_r, K_sp, K_sv, strict=True)])
    np.testing.assert_allclose(servo.gain, Lam, rtol=1e-14)
    rng = np.random.default_rng(24)
    for _ in range(5):
        cmd, vel = rng.normal(size=(2, Lam.size))
        # eq. (24): tau = Lambda (theta_dot_c - theta_dot)
        np.testing.assert_allclose(servo.torque(cmd, vel), Lam * (cmd - vel), rtol=1e-12)
        # eq. (25): V_ref = G_r K_sv theta_dot_c
        np.testing.assert_allclose(servo.voltage(cmd), G_r * K_sv * cmd, rtol=1e-14)


def test_servo_armature_is_the_models_armature_on_the_joints(pair, servo):
    arm = pair.model.armature[pair.fmodel.theta_idx_v]
    np.testing.assert_allclose(servo.armature, arm, rtol=1e-14)
    np.testing.assert_allclose(arm, _param("gear_ratio") ** 2 * _param("rotor_inertia"), rtol=1e-14)
    # The springs carry no motor inertia.
    np.testing.assert_array_equal(pair.model.armature[pair.fmodel.e_idx_v], 0.0)


def test_servo_loops_are_clearly_faster_than_the_position_loop(pair, servo, q_rest):
    """Poles of the velocity loops, Lambda v = s M_theta_theta v, beyond 5 K_zp."""
    th = pair.fmodel.theta_idx_v
    M = SystemState(pair, q_rest).M[np.ix_(th, th)]
    poles = scipy.linalg.eigh(np.diag(servo.gain), M, eigvals_only=True)
    assert poles.min() > 5.0 * EXP.K_zp


@pytest.mark.parametrize(
    "field, value",
    [("gear_ratio", 0.0), ("K_sp", -0.1), ("K_sv", np.nan), ("rotor_inertia", -1e-5)],
)
def test_servo_rejects_bad_parameters(servo, field, value):
    kwargs = {k: getattr(servo, k).copy() for k in ("gear_ratio", "K_sp", "K_sv", "rotor_inertia")}
    kwargs[field][1] = value
    with pytest.raises(InvalidInputError):
        VelocityServo(**kwargs)


# ---------------------------------------------------------------------- quintic
@pytest.fixture(scope="module")
def quintic():
    rng = np.random.default_rng(5)
    start, goal = rng.normal(size=(2, 3))
    return QuinticTrajectory(start, goal, 0.4, 2.5)


def test_quintic_starts_and_ends_at_rest(quintic):
    q = quintic
    t_end = q.t0 + q.duration
    np.testing.assert_allclose(q.position(q.t0), q.start, atol=1e-15)
    np.testing.assert_allclose(q.position(t_end), q.goal, atol=1e-15)
    for t in (0.0, q.t0, t_end, t_end + 1.0):
        np.testing.assert_array_equal(q.velocity(t), 0.0)
    # Held before and after the motion.
    np.testing.assert_array_equal(q.position(0.0), q.start)
    np.testing.assert_allclose(q.position(t_end + 3.0), q.goal, atol=1e-15)
    # Zero acceleration at both ends (finite differences of the velocity).
    h = 1e-6
    for t in (q.t0, t_end):
        acc = (q.velocity(t + h) - q.velocity(t - h)) / (2 * h)
        assert np.max(np.abs(acc)) < 1e-4


def test_quintic_velocity_is_the_derivative_of_the_position(quintic):
    r"""Central differences of p(t) within their own error bound.

    :math:`p = p_0 + d\,s(\tau)`: ``s`` rounds to ~40 eps (its polynomial has terms
    up to 31 for a value >= tau^3), so one evaluation of p errs by at most
    :math:`\epsilon_p = \epsilon(|p_0| + |p_1| + 40|d|)` and the difference by
    :math:`\epsilon_p/h`; the truncation is :math:`h^2|p^{(3)}|/6` with
    :math:`|s^{(3)}| \le 60/T^3`. h = 1e-5 balances the two (~1e-9 m/s). The
    steps t +- h themselves round to one ulp of t: a relative error ulp(t)/h.
    """
    q = quintic
    h = 1e-5
    d = np.abs(q.goal - q.start)
    eps = np.finfo(float).eps
    rounding = eps * (np.abs(q.start) + np.abs(q.goal) + 40 * d) / h
    bound = rounding + h**2 / 6 * 60 / q.duration**3 * d
    assert np.all(bound < 1e-8 * np.max(d) / q.duration)  # far below the speeds compared
    for t in np.linspace(q.t0 + 0.01, q.t0 + q.duration - 0.01, 23):
        fd = (q.position(t + h) - q.position(t - h)) / (2 * h)
        v = q.velocity(t)
        step = np.abs(v) * eps * (t + h) / h
        assert np.all(np.abs(v - fd) <= bound + step), (t, v - fd, bound)
    # Straight line, peak speed 15/8 |goal - start| / T at mid-motion.
    d = q.goal - q.start
    mid = q.t0 + 0.5 * q.duration
    np.testing.assert_allclose(q.velocity(mid), 15.0 / 8.0 * d / q.duration, rtol=1e-12)
    p = q.position(q.t0 + 0.3 * q.duration) - q.start
    np.testing.assert_allclose(np.cross(p, d), 0.0, atol=1e-14)


def test_quintic_batches_are_the_pointwise_values_bit_for_bit(quintic):
    """positions/velocities feed the law in the scenario loop: the same bits as position(t)."""
    q = quintic
    ts = np.concatenate([[0.0, q.t0], np.linspace(q.t0, q.t0 + q.duration, 37), [9.0]])
    np.testing.assert_array_equal(q.positions(ts), [q.position(t) for t in ts])
    np.testing.assert_array_equal(q.velocities(ts), [q.velocity(t) for t in ts])
    assert not np.signbit(q.velocities([0.0, 9.0])).any()  # +0.0 outside the motion


def test_quintic_grids_are_the_pointwise_values_bit_for_bit():
    """The vectorised progress (clip, Python's powers) and the grids found once per grid.

    Random plans and times (before, across and after the motion, on its ends): every
    batch is the pointwise values' bits, signs of zeros included; a grid asked twice
    gives the same bits, and what it returns is the caller's own.
    """
    rng = np.random.default_rng(29)
    for trial in range(40):
        start, goal = rng.normal(size=(2, 3))
        t0, duration = (0.0, 4.0) if trial == 0 else (rng.uniform(0, 2), rng.uniform(0.1, 5))
        q = QuinticTrajectory(start, goal, t0, duration)
        ts = np.concatenate([rng.uniform(-1, 9, 60), [t0, t0 + duration, 0.0]])
        pos, vel = q.positions(ts), q.velocities(ts)
        assert pos.tobytes() == np.array([q.position(t) for t in ts]).tobytes()
        assert vel.tobytes() == np.array([q.velocity(t) for t in ts]).tobytes()
        n, period = int(rng.integers(1, 500)), float(rng.choice([0.015, 0.01, 1 / 3]))
        for _ in range(2):  # the second from the grid's cache
            t, p, v = q.sampled(n, period)
            grid = np.arange(n) * period
            assert t.tobytes() == grid.tobytes()
            assert p.tobytes() == q.positions(grid).tobytes()
            assert v.tobytes() == q.velocities(grid).tobytes()
            p[:] = np.nan  # the caller's own arrays
        along = q.t0 + np.linspace(0.0, q.duration, 50)
        assert q.samples().tobytes() == q.positions(along).tobytes()


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(start=np.zeros(2), goal=np.ones(3), t0=0.0, duration=1.0),
        dict(start=np.zeros(3), goal=[0, np.inf, 0], t0=0.0, duration=1.0),
        dict(start=np.zeros(3), goal=np.ones(3), t0=-1.0, duration=1.0),
        dict(start=np.zeros(3), goal=np.ones(3), t0=0.0, duration=0.0),
    ],
)
def test_quintic_rejects_bad_input(kwargs):
    with pytest.raises(InvalidInputError):
        QuinticTrajectory(**kwargs)


# ------------------------------------------------------------ controller inputs
@pytest.mark.parametrize(
    "overrides",
    [
        dict(K_zp=np.full(6, 4.0)),  # wrong shape
        dict(K_zp=-4.0),
        dict(K_zp=np.full((12, 12), 4.0)),  # not diagonal
        dict(K_hp=-0.4),
        dict(K_hp=np.r_[np.full(11, 0.4), -0.4]),
        dict(K_hp=np.full(12, np.nan)),
        dict(K_hp=np.ones((3, 4))),
        dict(law="integral", K_i=-16.0),
        dict(law="paper", K_i=-16.0),  # unused by the paper law, still a bad input
        dict(law="integral", K_i=np.full(5, 16.0)),
        dict(servo_gain=np.full(5, 10.0)),  # wrong shape
        dict(servo_gain=np.r_[np.full(5, 10.0), -1.0]),
        dict(servo_gain=np.zeros(6)),
        dict(selection=np.full(12, 0.5)),  # not 0/1
        dict(selection=np.r_[np.ones(6), np.zeros(5), 2.0]),
        dict(selection=np.ones(6)),  # wrong length
        dict(selection=np.eye(12) + np.eye(12, k=1)),  # off-diagonal entries
        dict(law="pid"),
        dict(control_period=0.0),
        dict(control_period=-0.015),
    ],
    ids=lambda o: ",".join(f"{k}" for k in o),
)
def test_controller_rejects_bad_input(pair, servo, overrides):
    with pytest.raises(InvalidInputError) as info:
        controller(pair, servo, **overrides)
    assert isinstance(info.value, FlexarmError)


def test_gains_accept_scalar_vector_and_diagonal_matrix(pair, servo):
    K = np.linspace(0.1, 1.2, 12)
    a = controller(pair, servo, K_hp=K)
    b = controller(pair, servo, K_hp=np.diag(K))
    np.testing.assert_array_equal(a.K_hp, b.K_hp)
    np.testing.assert_array_equal(controller(pair, servo, K_zp=4.0).K_zp, np.full(12, 4.0))
    np.testing.assert_array_equal(
        controller(pair, servo, selection=np.diag(SEL_SWAPPED)).selection, SEL_SWAPPED
    )


def test_update_rejects_bad_references_and_sensor_data(pair, servo, q_rest):
    ctrl = controller(pair, servo)
    state = SystemState(pair, q_rest)
    z_d = workspace_position(state).z
    with pytest.raises(InvalidInputError):
        ctrl.update(state, np.zeros((2, 6)), 0.0, z_d[:6], np.zeros(12))
    with pytest.raises(InvalidInputError):
        ctrl.update(state, np.zeros((2, 6)), 0.0, z_d, np.full(12, np.nan))
    with pytest.raises(InvalidInputError):
        ctrl.update(state, np.zeros(12), 0.0, z_d, np.zeros(12))


# ------------------------------------------------------------------ singularity
def stretched_state(pair) -> SystemState:
    """Both arms straight along +x: every joint axis and both object frames on one line."""
    q = pair.q0.copy()
    q[pair.fmodel.theta_idx_v] = 0.0
    return SystemState(pair, q)


def test_singular_task_jacobian_raises(pair, servo, q_rest):
    ctrl = controller(pair, servo)
    assert ctrl.rank == pair.fmodel.n_theta  # full rank at the posture
    state = stretched_state(pair)
    sv = np.linalg.svd(ctrl.task_jacobian(state), compute_uv=False)
    assert sv[ctrl.rank - 1] < 1e-12 * sv[0]  # the configuration is singular
    z_d = workspace_position(SystemState(pair, q_rest)).z
    with pytest.raises(SingularityError) as info:
        ctrl.update(state, np.zeros((2, 6)), 0.0, z_d, desired_internal())
    assert isinstance(info.value, FlexarmError)
    assert "damping" in str(info.value)


def test_damped_inverse_gives_finite_commands_at_the_singularity(pair, servo, q_rest):
    ctrl = controller(pair, servo, damping=0.05)
    state = stretched_state(pair)
    z_d = workspace_position(SystemState(pair, q_rest)).z
    out = ctrl.update(state, np.zeros((2, 6)), 0.0, z_d, desired_internal())
    assert np.all(np.isfinite(out.velocity_command))
    # Damped least squares, J^T (J J^T + lambda^2 I)^-1, evaluated independently.
    J = ctrl.task_jacobian(state)
    rate = SEL_PAPER * ctrl.K_zp * out.z_error
    expected = J.T @ np.linalg.solve(J @ J.T + 0.05**2 * np.eye(12), rate)
    np.testing.assert_allclose(out.position_part, expected, atol=1e-10)


# ------------------------------------------------------ task forces and sensors
@pytest.fixture(scope="module")
def moving_state(pair, q_rest):
    """A closed-grasp state with random grasp-consistent velocities and random torques."""
    rng = np.random.default_rng(2024)
    state = SystemState(pair, q_rest)
    A = grasp_constraint(state).A
    v = (np.eye(pair.nv) - np.linalg.pinv(A) @ A) @ rng.normal(scale=0.3, size=pair.nv)
    state.update(q_rest, v)
    tau = rng.normal(scale=2.0, size=pair.fmodel.n_theta)
    return state, tau, forward_dynamics(state, tau)


def test_measured_internal_force_is_the_solvers_f_r(pair, servo, moving_state):
    state, _, fd = moving_state
    assert np.max(np.abs(fd.f_r)) > 0.1  # a non-trivial internal force
    meas = controller(pair, servo).measure(state, fd.f_h)
    R = meas.rotation_object_to_world
    np.testing.assert_allclose(meas.h[6:12], object_frame(R, fd.f_r), atol=1e-8)
    np.testing.assert_allclose(meas.h[:6], fd.f_a, atol=1e-8)
    np.testing.assert_allclose(meas.z[:6], workspace_position(state).z[:6], atol=1e-15)


def test_measured_task_forces_match_the_free_flyer_reference(pair, servo, moving_state):
    """Against Pinocchio's constraintDynamics on the object as a free-flyer body."""
    state, tau, fd = moving_state
    meas = controller(pair, servo).measure(state, fd.f_h)
    R = meas.rotation_object_to_world
    ref = FreeFlyerReference(pair).forward_dynamics(state.q, state.v, tau)
    f_r_ref = object_frame(R, 0.5 * (ref.f_b[0] - ref.f_b[1]))
    f_a_ref = ref.f_b[0] + ref.f_b[1]
    determined = [0, 1, 2, 5]  # x, y, z, rz; rx and ry are statically indeterminate
    np.testing.assert_allclose(meas.h[6:12][determined], f_r_ref[determined], atol=1e-6)
    np.testing.assert_allclose(meas.h[:6][determined], f_a_ref[determined], atol=1e-6)


# --------------------------------------------------------- selection S vs I - S
@pytest.mark.parametrize("which", ["paper", "swapped"])
def test_selection_decides_which_references_drive_the_command(pair, servo, q_rest, which):
    """Eqs. (27)-(29): z_d acts only through S, h_d only through I - S."""
    S = SEL_PAPER if which == "paper" else SEL_SWAPPED
    pos = slice(0, 6) if which == "paper" else slice(6, 12)
    force = slice(6, 12) if which == "paper" else slice(0, 6)
    ctrl = controller(pair, servo, selection=S)
    state = SystemState(pair, q_rest)
    rng = np.random.default_rng(27)
    z_d = workspace_position(state).z + rng.normal(scale=1e-3, size=12)
    h_d = desired_internal() + rng.normal(size=12)
    f_h = np.zeros((2, 6))
    base = ctrl.update(state, f_h, 0.0, z_d, h_d).velocity_command
    J = ctrl.task_jacobian(state)

    def command(dz=None, dh=None):
        z = z_d + (0 if dz is None else dz)
        h = h_d + (0 if dh is None else dh)
        return ctrl.update(state, f_h, 0.0, z, h).velocity_command

    # References of the other kind are ignored in each block.
    dz = np.zeros(12)
    dz[force] = rng.normal(scale=1e-2, size=6)
    np.testing.assert_allclose(command(dz=dz), base, atol=1e-12)
    dh = np.zeros(12)
    dh[pos] = rng.normal(scale=5.0, size=6)
    np.testing.assert_allclose(command(dh=dh), base, atol=1e-12)
    # Positions drive the position-controlled block: J^+ S K_zp dz (translations, linear).
    dz = np.zeros(12)
    dz[pos.start : pos.start + 3] = rng.normal(scale=1e-2, size=3)
    delta = command(dz=dz) - base
    np.testing.assert_allclose(delta, np.linalg.pinv(J) @ (S * ctrl.K_zp * dz), atol=1e-12)
    assert np.linalg.norm(delta) > 1e-3
    # Forces drive the force-controlled block: Lambda^-1 J^T (I - S) K_hp dh.
    dh = np.zeros(12)
    dh[force.start + PLANAR] = rng.normal(scale=5.0, size=3)
    delta = command(dh=dh) - base
    np.testing.assert_allclose(delta, J.T @ ((1 - S) * ctrl.K_hp * dh) / servo.gain, atol=1e-12)
    assert np.linalg.norm(delta) > 1e-3


def test_integral_law_accumulates_force_error_in_controllable_force_directions(pair, servo, q_rest):
    K_i = 16.0
    ctrl = controller(pair, servo, law="integral", K_i=K_i)
    paper = controller(pair, servo, law="paper", K_i=K_i)
    state = SystemState(pair, q_rest)
    z_d = workspace_position(state).z
    h_d = np.arange(1.0, 13.0)
    f_h = np.zeros((2, 6))
    for _ in range(3):
        out = ctrl.update(state, f_h, 0.0, z_d, h_d)
        paper.update(state, f_h, 0.0, z_d, h_d)
    eh = out.h_error
    mask = (1 - SEL_PAPER) * ctrl.controllable
    np.testing.assert_allclose(ctrl.integral_state, 3 * EXP.control_period * mask * eh)
    np.testing.assert_array_equal(paper.integral_state, 0.0)
    # Out-of-plane internal force (z, rx, ry) cannot be acted on, so it is not integrated.
    np.testing.assert_array_equal(ctrl.integral_state[[8, 9, 10]], 0.0)
    J = ctrl.task_jacobian(state)
    force = (1 - SEL_PAPER) * (ctrl.K_hp * eh + K_i * ctrl.integral_state)
    np.testing.assert_allclose(out.force_part, J.T @ force / servo.gain, atol=1e-12)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.integral_state, 0.0)


# ------------------------------------------- the paper's law at rest (statics)
def static_balance(pair, ctrl, q_start, z_d, h_d, gain):
    """Rest state of the closed chain driven by the sampled controller and the servos.

    At rest (v = 0) the servo torque is Lambda theta_dot_c (eq. 24) with the
    command of eqs. (27)-(29) evaluated at the rest state and its wrist wrenches.
    Unknowns: q (joint angles and deflections) and f_r; equations: the joint
    and deflection rows of eq. (21) at rest, L tau - K q - g - A^T f_r = 0, and
    the loop closure c(q) = 0. Solved by Gauss-Newton with a finite-difference
    Jacobian (minimum-norm steps: the planar weld has rank 4). No time stepping.
    """
    state = SystemState(pair, q_start)
    nv = pair.nv
    assert pair.nq == nv  # revolute and prismatic joints only: q + dq is the integration
    zero_v, zero_acc = np.zeros(nv), np.zeros((2, 6))

    def residual(x):
        q, f_r = q_start + x[:nv], x[nv:]
        state.update(q, zero_v, check=False)
        _, f_h, _ = hand_wrenches(state, zero_acc, f_r)
        out = ctrl.update(state, f_h, 0.0, z_d, h_d)
        con = grasp_constraint(state)
        r = np.concatenate(
            [generalized_force(state, gain * out.velocity_command) - con.A.T @ f_r, con.error]
        )
        return r, out

    x = np.zeros(nv + pair.n_constraints)
    for _ in range(20):
        r, out = residual(x)
        if np.max(np.abs(r)) < 1e-10:
            return out
        jac = np.empty((r.size, x.size))
        eps = 1e-7
        for j in range(x.size):
            dx = np.zeros(x.size)
            dx[j] = eps
            jac[:, j] = (residual(x + dx)[0] - r) / eps
        x = x - np.linalg.lstsq(jac, r, rcond=1e-10)[0]
    raise AssertionError(f"static balance did not converge (residual {np.max(np.abs(r)):.2e})")


@pytest.mark.parametrize("K_hp", [0.2, 0.4, 0.7])
def test_paper_law_at_rest_holds_Khp_over_1_plus_Khp_of_the_target(pair, servo, q_rest, K_hp):
    """Eq. (24) + eq. (29) at rest: the servo needs a velocity error to hold the squeeze."""
    ctrl = controller(pair, servo, K_hp=K_hp, law="paper")
    z_d = workspace_position(SystemState(pair, q_rest)).z
    h_d = desired_internal()
    out = static_balance(pair, ctrl, q_rest, z_d, h_d, servo.gain)
    ratio = K_hp / (1.0 + K_hp)
    np.testing.assert_allclose(out.measurement.h[[6, 11]], ratio * h_d[[6, 11]], rtol=1e-6)
    assert abs(out.measurement.h[7]) < 1e-6  # F_ry stays at its reference 0
    # ... while the absolute pose sits at its reference.
    np.testing.assert_allclose(out.z_error[PLANAR], 0.0, atol=1e-9)


def test_the_gains_are_fixed_at_construction(pair, servo):
    """The law forms S K_zp, (I - S) K_hp ... once: the gain arrays are read-only, and the
    caller's own arrays are copied, not frozen."""
    K_hp = np.full(12, 0.4)
    ctrl = SymmetricHybridController(pair, servo.gain, SEL_PAPER, 1.0, K_hp, 0.015)
    for name in ("selection", "K_zp", "K_hp", "K_i", "controllable"):
        with pytest.raises(ValueError):
            getattr(ctrl, name)[0] = 0.0
    K_hp[0] = 0.9  # the caller's array stays writeable and does not reach the controller
    assert ctrl.K_hp[0] == 0.4
