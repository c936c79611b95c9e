"""The compiled step kernel against the Python path (the reference) and Pinocchio.

Every comparison runs both paths in this process on the same inputs: the
kernel's period of steps against :class:`SemiImplicitEuler`, its wrist sensors
against :func:`forward_dynamics`, its task vectors against the controller's,
its KKT solve against :class:`KKTSolver` (and the KKT conditions themselves),
the 1 s scenario's state and CSV against the Python run. The mass matrix and
nonlinear effects are checked against Pinocchio's ``crba`` / ``rnea`` called
from Python, an independent pair of algorithms.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from flexarm import InvalidInputError
from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import CSV_COLUMNS, Experiment, run_experiment, write_csv
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario.servo import VelocityServo
from flexarm.dynamics import build_forward_dynamics_kkt, forward_dynamics
from flexarm.integrator import SemiImplicitEuler
from flexarm.kkt import KKTSolver, KKTSystem
from flexarm.simulation import simulate
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

#: ~100 ulp of 1: the floor of a comparison between two code paths (C++ vs
#: Python, Eigen vs BLAS) of a quantity of scale 1; multiply by the scale.
ROUND = 100 * np.finfo(float).eps
needs_kernel = pytest.mark.skipif(not fk.AVAILABLE, reason=f"no kernel: {fk.UNAVAILABLE_REASON}")
EXP_1S = dataclasses.replace(Experiment(), duration=1.0)


def test_the_kernel_is_built():
    """A failed compile must show here (the install itself does not fail on it)."""
    if os.environ.get(fk.KERNEL_ENV, "").lower() == "python":
        pytest.skip("FLEXARM_KERNEL=python chooses the Python path")
    assert fk.AVAILABLE, fk.UNAVAILABLE_REASON


# ----------------------------------------------------------------- systems
@pytest.fixture(scope="module")
def planar_grasp():
    """ADAM with the planar grasp (x, y, rz): a grasp variant without zero rows."""
    return adam_system(constrained=("x", "y", "rz"))


@pytest.fixture(scope="module")
def beam():
    """ADAM with the pivot link model (revolute spring joints)."""
    return adam_system(model="beam")


@pytest.fixture(scope="module")
def beam2():
    """ADAM with the coupled 2x2 cantilever link model (non-diagonal K and C)."""
    return adam_system(model="beam2")


@pytest.fixture(scope="module")
def precise():
    """ADAM with segmented links: stiff springs (implicit) and a whitened KKT solve."""
    return adam_system(model="precise", segments=2)


@pytest.fixture(params=["adam", "ur5_pair", "planar_grasp", "beam", "beam2", "precise"])
def system(request):
    return request.getfixturevalue(request.param)


# ------------------------------------------------------------- the model
@needs_kernel
def test_the_model_reaches_cpp_by_serialization_and_gives_pinocchios_terms(system, drifted_state):
    kern = fk.StepKernel(system, 1e-3)
    assert kern._k.model_string() == system.model.saveToString()
    q, v, _ = drifted_state(system, 1)
    kern.set_state(q, v)
    data = system.model.createData()
    M = pin.crba(system.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    nle = pin.rnea(system.model, data, q, v, np.zeros(system.nv))
    np.testing.assert_allclose(kern._k.mass_matrix(), M, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kern._k.nonlinear_effects(), nle, rtol=0, atol=1e-10)
    st = SystemState(system, q, v)
    # Differences of hand poses of scale 1 m / 1 rad from two FK codes: ROUND.
    np.testing.assert_allclose(kern.closure_error(), st.closure_error(), rtol=0, atol=ROUND)


# ------------------------------------------------------------- the step
@needs_kernel
@pytest.mark.parametrize("implicit_springs", [False, True])
def test_a_control_period_is_the_python_steps(system, implicit_springs, drifted_state):
    """15 steps with the servo held: q, v, impulse and closure as SemiImplicitEuler."""
    q, v, rng = drifted_state(system, 2)
    fm = system.fmodel
    gain = rng.uniform(0.5, 2.0, fm.n_theta)
    command = 0.1 * rng.standard_normal(fm.n_theta)
    tau = rng.standard_normal(fm.n_theta)
    integ = SemiImplicitEuler(system, 1e-3, implicit_springs=implicit_springs or None)
    state = SystemState(system, q, v)
    closure = 0.0
    for _ in range(15):
        integ.step(state, tau, servo_gain=gain, velocity_command=command)
        closure = max(closure, float(np.max(np.abs(state.closure_error()))))
    kern = fk.StepKernel(system, 1e-3, implicit_springs=integ.implicit_springs)
    kern.set_state(q, v)
    period = kern.advance(15, tau, gain, command)
    np.testing.assert_allclose(kern.q, state.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kern.v, state.v, rtol=0, atol=1e-10)
    np.testing.assert_allclose(period.impulse, integ.last_impulse, rtol=0, atol=1e-10)
    assert period.closure_max == pytest.approx(closure, rel=1e-6, abs=ROUND)  # 1 m scale


@needs_kernel
def test_the_implicit_springs_change_the_step_as_dt2_K(adam, drifted_state):
    """With implicit springs the step differs, by the dt^2 K term only (checked in Python)."""
    q, v, _ = drifted_state(adam, 3)
    out = []
    for implicit in (False, True):
        kern = fk.StepKernel(adam, 1e-3, implicit_springs=implicit)
        kern.set_state(q, v)
        kern.advance(1)
        out.append(kern.v)
    assert np.max(np.abs(out[0] - out[1])) > 1e-9
    integ = SemiImplicitEuler(adam, 1e-3, implicit_springs=True)
    state = SystemState(adam, q, v)
    integ.step(state)
    np.testing.assert_allclose(out[1], state.v, rtol=0, atol=1e-10)


# ---------------------------------------------------------- the sensors
@needs_kernel
@pytest.mark.parametrize("sensor_solver", fk.SENSOR_SOLVERS)
def test_wrist_sensors_are_forward_dynamics(system, sensor_solver, drifted_state):
    """Both sensor solves against the Python path's (ProxSuite to eps_abs = 1e-10)."""
    q, v, rng = drifted_state(system, 4)
    tau = rng.standard_normal(system.fmodel.n_theta)
    kern = fk.StepKernel(system, 1e-3, sensor_solver=sensor_solver)
    kern.set_state(q, v)
    sens = kern.sense(tau)
    fd = forward_dynamics(SystemState(system, q, v), tau)
    scale = max(1.0, np.max(np.abs(fd.f_h)))
    np.testing.assert_allclose(sens.ddq, fd.ddq, rtol=0, atol=1e-8 * np.max(np.abs(fd.ddq)))
    np.testing.assert_allclose(sens.f_r, fd.f_r, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(sens.f_b, fd.f_b, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(sens.f_h, fd.f_h, rtol=0, atol=1e-9 * scale)
    assert sens.rank == fd.rank


@needs_kernel
def test_tree_wrist_sensors_solve_their_kkt_system_to_rounding(system, drifted_state):
    """sensor_solver="tree" is a direct solve: the KKT conditions of eqs. (19)-(22),
    H x + g + A^T lambda = 0 and A x = b, built in Python (crba, rnea: independent of the
    tree), hold to ~100 ulp of the terms' sizes, where ProxSuite stops at eps_abs."""
    q, v, rng = drifted_state(system, 6)
    tau = rng.standard_normal(system.fmodel.n_theta)
    kern = fk.StepKernel(system, 1e-3, sensor_solver="tree")
    kern.set_state(q, v)
    kern.advance(3)  # the sensors then reuse the step's own forward pass
    sens = kern.sense(tau)
    state = SystemState(system, kern.q, kern.v)
    kkt = build_forward_dynamics_kkt(state, tau)
    lam = sens.f_r[system.constrained_idx]
    x = sens.ddq
    inf = lambda a: np.max(np.abs(a))  # noqa: E731
    size = inf(kkt.H) * inf(x) * system.nv + inf(kkt.A) * inf(lam) * lam.size + inf(kkt.g)
    assert inf(kkt.H @ x + kkt.g + kkt.A.T @ lam) <= ROUND * size
    assert inf(kkt.A @ x - kkt.b) <= ROUND * (inf(kkt.A) * inf(x) * system.nv + inf(kkt.b))


@needs_kernel
def test_the_sensor_solver_is_checked_and_read_from_the_environment(adam, monkeypatch):
    with pytest.raises(InvalidInputError, match="sensor_solver"):
        fk.StepKernel(adam, 1e-3, sensor_solver="dense")
    monkeypatch.setenv(fk.SENSOR_ENV, "tree")
    assert fk.StepKernel(adam, 1e-3).sensor_solver == "tree"
    monkeypatch.setenv(fk.SENSOR_ENV, "exact")
    with pytest.raises(InvalidInputError, match=fk.SENSOR_ENV):
        fk.StepKernel(adam, 1e-3)
    monkeypatch.delenv(fk.SENSOR_ENV)
    assert fk.StepKernel(adam, 1e-3).sensor_solver == "proxsuite"


@needs_kernel
def test_task_sample_is_the_controllers_measurement(adam, drifted_state):
    q, v, rng = drifted_state(adam, 5)
    fm = adam.fmodel
    tau = rng.standard_normal(fm.n_theta)
    gain = VelocityServo.adam().gain
    exp = Experiment()
    ctrl = SymmetricHybridController(adam, gain, exp.selection, 1.0, 0.4, 0.015)
    kern = fk.StepKernel(adam, 1e-3)
    kern.set_state(q, v)
    z, h, R_a, J, f_r, q_k, (U, sv, Vt) = kern.task_sample(tau)
    state = SystemState(adam, q, v)
    fd = forward_dynamics(state, tau)
    meas = ctrl.measure(state, fd.f_h)
    scale = max(1.0, np.max(np.abs(meas.h)))
    # z, R_a and J are closed-form kinematics computed by C++ (Eigen, the kernel's
    # flags) and by Python (Pinocchio's bindings, NumPy): different code paths, so
    # ~100 ulp of each quantity's scale, never less (ROUND).
    np.testing.assert_allclose(z, meas.z, rtol=0, atol=ROUND * max(1.0, np.max(np.abs(meas.z))))
    np.testing.assert_allclose(h, meas.h, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(R_a, meas.rotation_object_to_world, rtol=0, atol=ROUND)
    J_py = ctrl.task_jacobian(state)
    np.testing.assert_allclose(J, J_py, rtol=0, atol=ROUND * np.max(np.abs(J_py)))
    np.testing.assert_allclose(f_r, fd.f_r, rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(q_k, q)  # the state it was given, copied
    # A backward-stable SVD (Eigen's here, LAPACK's in NumPy) is exact for J + dJ with
    # ||dJ||_2 <= p(n) eps ||J||_2; by Weyl each singular value moves by at most
    # ||dJ||_2, so both factorisations and the singular values agree to
    # n ROUND sigma_max (absolute: a small sigma has no relative accuracy).
    n_svd = min(J.shape)
    svd_tol = n_svd * ROUND * sv[0]
    np.testing.assert_allclose((U * sv) @ Vt, J, rtol=0, atol=svd_tol)
    np.testing.assert_allclose(sv, np.linalg.svd(J, compute_uv=False), rtol=0, atol=svd_tol)
    # The pseudo-inverse of J + dJ (same rank) moves by <= 2 ||J^+||^2 ||dJ||
    # (Wedin): 2 svd_tol / sigma_min^2 here.
    pinv_tol = 2 * svd_tol / sv[ctrl.rank - 1] ** 2
    np.testing.assert_allclose(ctrl._pinv(J, (U, sv, Vt)), np.linalg.pinv(J), rtol=0, atol=pinv_tol)
    assert pinv_tol < 1e-9 * np.max(np.abs(np.linalg.pinv(J)))  # still a strong check


@needs_kernel
def test_record_is_advance_then_task_sample_bit_for_bit(system, drifted_state):
    """One call: the period as advance(), then the sample as task_sample() with the
    scenario's servo torque gain (command - theta_dot) + tau_ff, bit for bit (these
    are the law's inputs), into the record row and in the layouts the law is given."""
    q, v, rng = drifted_state(system, 7)
    fm = system.fmodel
    gain = 1.0 + rng.random(fm.n_theta)
    cmd = 0.05 * rng.standard_normal(fm.n_theta)
    tau_ff = 0.1 * rng.standard_normal(fm.n_theta)
    implicit = SemiImplicitEuler(system, 1e-3).implicit_springs  # as the scenario decides
    a = fk.StepKernel(system, 1e-3, implicit_springs=implicit)
    b = fk.StepKernel(system, 1e-3, implicit_springs=implicit)
    a.set_state(q, v)
    b.set_state(q, v)
    rec = a.sample_record(3, gain)
    closure = a.record(rec, 1, 5, cmd, tau_ff=tau_ff)
    period = b.advance(5, None, gain, cmd)
    assert closure == period.closure_max == rec.closure[1]
    tau = gain * (cmd - b.v[fm.theta_idx_v]) + tau_ff
    z, h, R_a, J, f_r, q_b, (U, sv, Vt) = b.task_sample(tau)
    for got, want in [
        (rec.z[1], z),
        (rec.h[1], h),
        (rec.rotation_object_to_world[1], R_a),
        (rec.f_r[1], f_r),
        (rec.q[1], q_b),
        (rec.theta_dot[1], b.v[fm.theta_idx_v]),
        (rec.tau[1], tau),
        (rec.task_jacobian, J),
        (rec.svd[0], U),
        (rec.svd[1], sv),
        (rec.svd[2], Vt),
    ]:
        np.testing.assert_array_equal(got, want)
    for arr in (rec.rotation_object_to_world[1], rec.task_jacobian, rec.svd[0], rec.svd[2]):
        assert arr.flags.f_contiguous  # as pybind11 hands Eigen matrices to NumPy
    assert not rec.z[[0, 2]].any() and not rec.q[[0, 2]].any()  # other rows untouched
    # n = 0 samples the current state and records the closure it is given.
    a.record(rec, 2, 0, cmd, closure=0.25)
    assert rec.closure[2] == 0.25
    np.testing.assert_array_equal(rec.q[2], rec.q[1])


@needs_kernel
def test_bad_record_inputs_raise_flexarm_errors(adam):
    kern = fk.StepKernel(adam, 1e-3)
    gain = VelocityServo.adam().gain
    with pytest.raises(InvalidInputError) as info:
        kern.sample_record(0, gain)
    assert info.value.field == "n_samples"
    with pytest.raises(InvalidInputError) as info:
        kern.sample_record(4, gain[:2])
    assert info.value.field == "servo_gain"
    rec = kern.sample_record(4, gain)
    with pytest.raises(InvalidInputError) as info:
        kern.record(rec, 4, 1, np.zeros(gain.size))  # row 4 of 4
    assert info.value.field == "record" and "sample index" in str(info.value)
    with pytest.raises(InvalidInputError):
        kern.record(rec, 0, 1, np.zeros(2))


# ------------------------------------------------------------- the KKT
@needs_kernel
@pytest.mark.parametrize("case", ["full", "zero rows", "dependent rows", "ill-conditioned"])
def test_the_kkt_rank_handling_is_kktsolvers(case):
    """Random systems for each branch of the row reduction (and the whitening)."""
    rng = np.random.default_rng(6)
    n, m = 10, 6
    B = rng.standard_normal((n, n))
    H = B @ B.T + n * np.eye(n)
    if case == "ill-conditioned":
        H[0, 0] += 1e7  # condition number above WHITEN_CONDITION
    A = rng.standard_normal((m, n))
    if case == "zero rows":
        A[[1, 4]] = 0.0
    if case == "dependent rows":
        A[5] = A[0] - 2.0 * A[2]
    g = rng.standard_normal(n)
    b = A @ rng.standard_normal(n)  # consistent right-hand side
    py = KKTSolver().solve(KKTSystem(H, g, A, b))
    x, lam, rank, _ = fk._ext.solve_kkt(H, g, A, b, 1e-10, 1e-7, 1000)
    assert rank == py.rank
    np.testing.assert_allclose(x, py.x, rtol=0, atol=1e-8)
    np.testing.assert_allclose(lam, py.multiplier, rtol=0, atol=1e-7)
    # The KKT conditions themselves, and the minimum-norm multiplier.
    np.testing.assert_allclose(H @ x + g + A.T @ lam, 0.0, atol=1e-7)
    np.testing.assert_allclose(A @ x, b, atol=1e-8)
    null = np.linalg.svd(A.T)[2][rank:]  # directions of lambda that A^T does not see
    np.testing.assert_allclose(null @ lam, 0.0, atol=1e-7)


# ------------------------------------------------------------ the scenario
@pytest.fixture(scope="module", params=["paper", "integral"])
def both_paths(request, tmp_path_factory):
    if not fk.AVAILABLE:
        pytest.skip(f"no kernel: {fk.UNAVAILABLE_REASON}")
    pair = adam_system()
    folder = tmp_path_factory.mktemp(f"paths-{request.param}")
    out = {}
    for path in ("python", "compiled"):
        r = run_experiment(pair, request.param, EXP_1S, kernel=path)
        write_csv(r, folder / f"{path}.csv")
        out[path] = r
    return pair, out, folder


def read_csv(path) -> np.ndarray:
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    return np.array(rows[1:], dtype=float)


def test_the_scenario_csv_is_the_same_to_1e9(both_paths):
    """1e-9 of each quantity's scale: m for positions, rad for angles, the force and
    moment references for F and N; physically zero columns (x_a, gamma_a, F_ry at
    rounding level) are held to that same absolute floor."""
    _, _, folder = both_paths
    py, ck = read_csv(folder / "python.csv"), read_csv(folder / "compiled.csv")
    exp = EXP_1S
    scale = {"F_rx": exp.internal_force, "F_ry": exp.internal_force, "N_rz": exp.internal_moment}
    for j, name in enumerate(CSV_COLUMNS):
        floor = 1e-9 * scale.get(name, 1.0)
        np.testing.assert_allclose(ck[:, j], py[:, j], rtol=1e-9, atol=floor, err_msg=name)


def test_the_scenario_state_is_the_same_after_one_second(both_paths):
    """The Python run's commands replayed on both physics paths: q and v within 1e-10."""
    pair, runs, _ = both_paths
    fm = pair.fmodel
    gain = VelocityServo.adam().gain
    n_sub = EXP_1S.steps_per_sample()
    q0 = closed_chain_equilibrium(pair).q
    state = SystemState(pair, q0)
    integ = SemiImplicitEuler(pair, EXP_1S.physics_step, beta=EXP_1S.baumgarte_beta)
    kern = fk.StepKernel(pair, EXP_1S.physics_step, beta=EXP_1S.baumgarte_beta)
    kern.set_state(q0, np.zeros(pair.nv))
    for command in runs["python"].command[:-1]:
        for _ in range(n_sub):
            integ.step(state, servo_gain=gain, velocity_command=command)
        kern.advance(n_sub, None, gain, command)
    np.testing.assert_allclose(kern.q, state.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(kern.v, state.v, rtol=0, atol=1e-10)
    # and the recorded commands themselves agree (the law runs on both measurements)
    cmd_scale = np.max(np.abs(runs["python"].command))
    np.testing.assert_allclose(
        runs["compiled"].command, runs["python"].command, rtol=0, atol=1e-9 * cmd_scale
    )
    assert fm.n_theta == gain.size


@needs_kernel
@pytest.mark.parametrize(
    "name", ["beam", "beam2", "precise", "planar_grasp", "ur5_pair", "joint_pair"]
)
def test_every_variant_runs_the_scenario_like_python(request, name):
    """1 s of the scenario (integral law) on each link model, the planar grasp, the
    spatial UR5 pair and ADAM with flexible joints (the law on the measured configuration,
    made in Python on both paths): the reported columns to 1e-9 of scale, q and v to 1e-10."""
    from flexarm.control import VelocityServo

    system = request.getfixturevalue(name)
    servo = None
    if name == "ur5_pair":  # Lambda = 40 N m s/rad per joint (test_scenario's UR5 servo)
        n = system.fmodel.n_theta
        servo = VelocityServo(
            np.full(n, 100.0), np.full(n, 0.2), np.full(n, 0.02), np.full(n, 1e-5)
        )
    runs = {
        path: run_experiment(system, "integral", EXP_1S, servo=servo, kernel=path)
        for path in ("python", "compiled")
    }
    py, ck = runs["python"], runs["compiled"]
    # 1e-9 of scale: m and rad; the 10 N and 0.5 N m references for F_rx, F_ry and N_rz
    scales = {4: EXP_1S.internal_force, 5: EXP_1S.internal_force, 6: EXP_1S.internal_moment}
    for j in range(py.report.shape[1]):
        floor = 1e-9 * scales.get(j, 1.0)
        np.testing.assert_allclose(ck.report[:, j], py.report[:, j], rtol=1e-9, atol=floor)
    np.testing.assert_allclose(ck.configurations, py.configurations, rtol=0, atol=1e-10)
    scale = np.max(np.abs(py.command))
    np.testing.assert_allclose(ck.command, py.command, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(ck.theta_dot, py.theta_dot, rtol=0, atol=1e-10 * max(1.0, scale))


# ------------------------------------------------------------- simulate
@needs_kernel
@pytest.mark.parametrize("with_torque", [False, True])
def test_simulate_runs_on_the_kernel_like_python(adam, with_torque):
    fm = adam.fmodel
    q0 = closed_chain_equilibrium(adam).q
    torque = (lambda t, s: 0.2 * np.sin(5.0 * t) * np.ones(fm.n_theta)) if with_torque else None
    a = simulate(adam, 0.05, 1e-3, q0=q0, torque=torque, record_every=5, kernel="python")
    b = simulate(adam, 0.05, 1e-3, q0=q0, torque=torque, record_every=5, kernel="compiled")
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.f_r, a.f_r, rtol=0, atol=1e-7 * max(1.0, np.abs(a.f_r).max()))
    # The closure stays at rounding level here (~1e-15 m): both paths only have to
    # agree to ~100 ulp of the 1 m reach, not on the rounding noise itself.
    np.testing.assert_allclose(b.closure, a.closure, rtol=1e-6, atol=ROUND)


# ------------------------------------------------------------- bad input
def test_path_choice_names_the_field_and_the_choices(monkeypatch):
    with pytest.raises(InvalidInputError) as info:
        fk.use_kernel("fortran")
    assert info.value.field == "kernel"
    monkeypatch.setenv(fk.KERNEL_ENV, "gpu")
    with pytest.raises(InvalidInputError) as info:
        fk.use_kernel()
    assert info.value.field == fk.KERNEL_ENV
    monkeypatch.setenv(fk.KERNEL_ENV, "python")
    assert fk.use_kernel() is False
    assert fk.use_kernel("python") is False


@needs_kernel
def test_bad_kernel_inputs_raise_flexarm_errors(adam):
    with pytest.raises(InvalidInputError):
        fk.StepKernel(adam, -1e-3)
    kern = fk.StepKernel(adam, 1e-3)
    with pytest.raises(InvalidInputError) as info:
        kern.advance(-1)
    assert info.value.field == "n"
    with pytest.raises(InvalidInputError) as info:
        kern.advance(1, servo_gain=np.ones(2))
    assert info.value.field == "servo_gain"
    with pytest.raises(InvalidInputError) as info:
        kern.set_state(np.full(adam.nq, np.nan), np.zeros(adam.nv))
    assert info.value.field == "q"
    with pytest.raises(InvalidInputError):
        fk.StepKernel("not a system", 1e-3)


def test_without_the_extension_flexarm_says_so_and_runs_python():
    """Hide flexarm._kernel: the import warns, 'auto' runs Python, 'compiled' refuses."""
    code = """
import sys, warnings
class Hide:
    def find_spec(self, name, path=None, target=None):
        if name == "flexarm._kernel":
            raise ImportError("hidden by the test")
sys.meta_path.insert(0, Hide())
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    import flexarm.kernel as fk
assert not fk.AVAILABLE
assert any(issubclass(x.category, fk.KernelUnavailableWarning) for x in w), w
assert "FLEXARM_KERNEL=python" in str(w[0].message)
assert fk.use_kernel() is False
try:
    fk.use_kernel("compiled")
except fk.KernelUnavailableError as exc:
    assert "python" in str(exc)
else:
    raise AssertionError("no KernelUnavailableError")
from flexarm.simulation import simulate
from flexarm.adam.system import adam_system
traj = simulate(adam_system(), 0.003, 1e-3)
assert traj.q.shape[0] == 4
print("ok")
"""
    env = {k: v for k, v in os.environ.items() if k != fk.KERNEL_ENV}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"


@pytest.fixture(scope="module")
def with_friction(pendulum_pair):
    """The welded pendulum pair (conftest) with URDF damping and Coulomb friction."""
    return pendulum_pair(0.05, 0.3, 0.4)


@needs_kernel
def test_urdf_joint_friction_is_in_the_kernel(with_friction, pendulum_pair):
    """Damping and tanh friction: implicit in the step, exact in the sensors (as Python)."""
    system = with_friction
    assert system.fmodel.joint_dynamics is not None and fk.use_kernel("auto", system)
    fm = system.fmodel
    rng = np.random.default_rng(12)
    q = system.q0.copy()  # the grasp closes there (no springs to settle)
    v = np.zeros(system.nv)
    v[fm.theta_idx_v] = 2e-3 * np.array([1.0, 1.0])  # inside and across the tanh band
    gain = np.array([0.8, 0.8])
    command = 0.01 * rng.standard_normal(fm.n_theta)
    integ = SemiImplicitEuler(system, 1e-3)
    state = SystemState(system, q, v)
    kern = fk.StepKernel(system, 1e-3)
    kern.set_state(q, v)
    sens = kern.sense(gain * (command - v[fm.theta_idx_v]))
    fd = forward_dynamics(state, gain * (command - v[fm.theta_idx_v]))
    np.testing.assert_allclose(sens.ddq, fd.ddq, rtol=0, atol=1e-9)
    for _ in range(15):
        integ.step(state, servo_gain=gain, velocity_command=command)
    kern.advance(15, None, gain, command)
    np.testing.assert_allclose(kern.q, state.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kern.v, state.v, rtol=0, atol=1e-10)
    # and the friction acts: without it the same period ends elsewhere
    bare = fk.StepKernel(pendulum_pair(0.0, 0.0, 0.4), 1e-3)
    bare.set_state(q, v)
    bare.advance(15, None, gain, command)
    assert np.max(np.abs(bare.v - kern.v)) > 1e-6
