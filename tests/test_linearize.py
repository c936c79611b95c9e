"""Linearisation of the closed chain with the velocity servo (eqs. 31-32).

Checked against central finite differences of the *nonlinear* forward dynamics
(:func:`flexarm.dynamics.forward_dynamics`, the ProxSuite KKT path) on the
manifold (``pin.integrate``), on the ADAM pair (planar, rank-4 weld) and on a
pair of flexible UR5s (spatial, full-rank weld, gravity on the joints).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest

from flexarm import InvalidInputError, SingularityError
from flexarm.adam.system import adam_system
from flexarm.control.scenario.servo import VelocityServo
from flexarm.dynamics import forward_dynamics, generalized_force
from flexarm.kkt import KKTSolver
from flexarm.linearize import (
    OperatingPoint,
    linearize,
    minimal_coordinates,
    rest_operating_point,
)
from flexarm.state import SystemState
from flexarm.workspace import workspace_position

REPO_EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Finite-difference step in q [m, rad]: ddq is smooth but not polynomial in q,
#: so the central difference has a truncation error h^2 |f'''| / 6 (estimated below).
H_Q = 1e-5
#: Step in v [m/s, rad/s] and in the command u [rad/s]: ddq is exactly quadratic in v
#: (Coriolis, A-dot q-dot) and affine in u (servo, damping), so the central difference
#: has no truncation error there and a large step only shrinks the rounding error.
H_V = 1e-3
#: KKT tolerance of the finite differences (ProxSuite absolute residual).
FD_EPS_ABS = 1e-14
#: Unit roundoff of float64.
U = np.finfo(float).eps / 2


def ur5_gain(system):
    return np.full(system.fmodel.n_theta, 15.0)


@pytest.fixture(scope="module")
def adam_squeezed(adam):
    """ADAM at rest squeezing the box with 10 N and 0.5 N m (geometric terms present)."""
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain, internal_force=[10.0, 0, 0, 0, 0, 0.5])
    return adam, point, linearize(adam, point)


@pytest.fixture(scope="module")
def beam2_squeezed():
    """ADAM with the coupled ``beam2`` link model (revolute and coupled springs)."""
    system = adam_system(model="beam2")
    gain = VelocityServo.adam().gain
    point = rest_operating_point(system, gain, internal_force=[10.0, 0, 0, 0, 0, 0.5])
    return system, point, linearize(system, point)


@pytest.fixture(scope="module")
def ur5_rest(ur5_pair):
    point = rest_operating_point(ur5_pair, ur5_gain(ur5_pair))
    return ur5_pair, point, linearize(ur5_pair, point)


class FiniteDifferences(NamedTuple):
    """Central differences of the nonlinear ddq and what bounds their error."""

    A_vq: np.ndarray
    A_vv: np.ndarray
    B: np.ndarray
    #: Richardson estimate of the truncation error of ``A_vq``: |D(2h) - D(h)| / 3.
    truncation_vq: np.ndarray
    #: Absolute error of one evaluation of ddq [m/s^2, rad/s^2].
    eps_f: float
    #: ||M^-1||_2 at the point [1/kg, 1/(kg m^2)].
    M_inv_norm: float


def fd_jacobians(system, point, h_q=H_Q, h_v=H_V) -> FiniteDifferences:
    r"""Central differences of ddq(q0 + dq, v, u0 + du) of the nonlinear dynamics.

    A central difference of a function evaluated to an absolute accuracy
    :math:`\epsilon_f` errs by at most :math:`\epsilon_f/h + h^2|f'''|/6`.
    :math:`\epsilon_f` is that of the KKT solve: its residual (``FD_EPS_ABS``) and
    the rounding of the generalised forces it balances (``nv`` ulp of their largest
    magnitude ``S``), both through :math:`\|M^{-1}\|_2`:
    :math:`\epsilon_f = \|M^{-1}\|_2\,(\epsilon_{abs} + n_v u S)`. The truncation
    term is zero in v and u and estimated in q by Richardson's |D(2h) - D(h)|/3.
    """
    fm = system.fmodel
    nv, nu, th = system.nv, fm.n_theta, fm.theta_idx_v
    state = SystemState(system, point.q)
    solver = KKTSolver(eps_abs=FD_EPS_ABS)
    gain, u0 = point.servo_gain, point.velocity_command

    def ddq(dq, v, du):
        state.update(pin.integrate(system.model, point.q, dq), v)
        return forward_dynamics(state, gain * (u0 + du - v[th]), solver).ddq

    def column(j, slot, h):
        args = [np.zeros(nv), np.zeros(nv), np.zeros(nu)]
        args[slot] = np.zeros(nu if slot == 2 else nv)
        args[slot][j] = h
        minus = [-a if i == slot else a for i, a in enumerate(args)]
        return (ddq(*args) - ddq(*minus)) / (2 * h)

    A_vq = np.column_stack([column(j, 0, h_q) for j in range(nv)])
    A_vq_2h = np.column_stack([column(j, 0, 2 * h_q) for j in range(nv)])
    A_vv = np.column_stack([column(j, 1, h_v) for j in range(nv)])
    B = np.column_stack([column(j, 2, h_v) for j in range(nu)])
    state.update(point.q, np.zeros(nv))
    M_inv_norm = np.linalg.norm(np.linalg.inv(state.M), 2)
    force = generalized_force(state, point.joint_torques, True, False)
    S = max(np.max(np.abs(force)), np.max(np.abs(point.joint_torques)))
    eps_f = M_inv_norm * (FD_EPS_ABS + nv * U * S)
    return FiniteDifferences(A_vq, A_vv, B, np.abs(A_vq_2h - A_vq) / 3, eps_f, M_inv_norm)


def fd_bounds(system, point, fd: FiniteDifferences) -> tuple[np.ndarray, float]:
    r"""Error bounds of ``A_vq`` (per entry) and of ``A_vv``, ``B`` (one number).

    ``A_vq``: :math:`\epsilon_f/h_q` plus twice the Richardson estimate of the
    truncation, plus the rounding of the linearisation's own central difference of
    :math:`A^T f_r` (step ``fd_step`` = 1e-6: :math:`n_v u |f_r| / h` through
    :math:`\|M^{-1}\|`). ``A_vv`` and ``B``: :math:`\epsilon_f/h_v`.
    """
    lin_fd = fd.M_inv_norm * system.nv * U * np.max(np.abs(point.f_r), initial=0.0) / 1e-6
    return fd.eps_f / H_Q + 2 * fd.truncation_vq + lin_fd, fd.eps_f / H_V


@pytest.mark.parametrize("case", ["adam_squeezed", "ur5_rest", "beam2_squeezed"])
def test_matches_finite_differences_of_nonlinear_dynamics(case, request):
    """Every entry within the finite differences' own error bound (:func:`fd_bounds`)."""
    system, point, lin = request.getfixturevalue(case)
    nv = system.nv
    fd = fd_jacobians(system, point)
    bound_q, bound_v = fd_bounds(system, point, fd)
    assert np.all(np.abs(lin.full.A[:nv, nv:] - fd.A_vq) <= bound_q)
    assert np.all(np.abs(lin.full.A[:nv, :nv] - fd.A_vv) <= bound_v)
    assert np.all(np.abs(lin.full.B[:nv] - fd.B) <= bound_v)
    # The bounds are far below the entries compared, so the test has power.
    assert np.max(bound_q) < 1e-5 * np.max(np.abs(fd.A_vq))
    assert bound_v < 1e-6 * min(np.max(np.abs(fd.A_vv)), np.max(np.abs(fd.B)))
    np.testing.assert_array_equal(lin.full.A[nv:, :nv], np.eye(nv))


def test_geometric_stiffness_matters(adam_squeezed, ur5_rest):
    """The linearised stiffness differs from the bare springs by more than the FD tolerance.

    (Gravity and the 10 N squeeze stiffen the rigid-body directions, where the
    springs give nothing; without these terms the FD test above would fail.)
    """
    for system, _, lin in (adam_squeezed, ur5_rest):
        N = lin.coordinates.basis
        bare = N.T @ system.fmodel.K @ N
        assert np.max(np.abs(lin.minimal.K - bare)) > 1e-4 * np.max(np.abs(bare))


@pytest.mark.parametrize("case", ["adam_squeezed", "ur5_rest"])
def test_minimal_form_removes_only_the_spurious_zero_modes(case, request):
    """Redundant spectrum = minimal spectrum + 2 rank(A) zeros."""
    system, _, lin = request.getfixturevalue(case)
    r = lin.coordinates.rank
    full = np.linalg.eigvals(lin.full.A)
    minimal = np.linalg.eigvals(lin.minimal.A)
    assert minimal.size == full.size - 2 * r
    scale = np.max(np.abs(full))
    n_zero_full = int(np.sum(np.abs(full) < 1e-7 * scale))
    n_zero_min = int(np.sum(np.abs(minimal) < 1e-7 * scale))
    assert n_zero_full - n_zero_min == 2 * r
    key = lambda s: (round(s.real, 4), round(s.imag, 4))  # noqa: E731
    nonzero_full = sorted((s for s in full if abs(s) >= 1e-7 * scale), key=key)
    nonzero_min = sorted((s for s in minimal if abs(s) >= 1e-7 * scale), key=key)
    np.testing.assert_allclose(nonzero_min, nonzero_full, rtol=1e-7)
    # The projection onto the null space: xi'' = N^T ddq along admissible motions.
    N = lin.coordinates.basis
    nv, n = system.nv, N.shape[1]
    np.testing.assert_allclose(
        lin.minimal.A[:n, n:], N.T @ lin.full.A[:nv, nv:] @ N, atol=1e-8 * scale
    )


def test_operating_point_is_at_rest_with_the_desired_internal_force(adam_squeezed):
    system, point, _ = adam_squeezed
    state = SystemState(system, point.q)
    fd = forward_dynamics(state, point.servo_gain * point.velocity_command)
    assert np.max(np.abs(fd.ddq)) < 1e-8
    assert np.max(np.abs(state.closure_error())) < 1e-10
    R_a = workspace_position(state).rotation_object_to_world
    f_obj = np.concatenate([R_a.T @ fd.f_r[:3], R_a.T @ fd.f_r[3:]])
    np.testing.assert_allclose(f_obj[[0, 5]], [10.0, 0.5], atol=1e-8)


def test_internal_force_output_matches_nonlinear_solve(ur5_rest):
    system, point, lin = ur5_rest
    rng = np.random.default_rng(3)
    nv = system.nv
    N = lin.coordinates.basis
    dq = N @ rng.standard_normal(N.shape[1]) * 1e-6
    dv = N @ rng.standard_normal(N.shape[1]) * 1e-6
    du = rng.standard_normal(system.fmodel.n_theta) * 1e-6
    state = SystemState(system, pin.integrate(system.model, point.q, dq), dv)
    th = system.fmodel.theta_idx_v
    tau = point.servo_gain * (point.velocity_command + du - dv[th])
    f_r = forward_dynamics(state, tau).f_r[system.constrained_idx]
    x = np.concatenate([dv, dq])
    predicted = point.f_r + lin.f_r_state @ x + lin.f_r_input @ du
    change = np.max(np.abs(f_r - point.f_r))
    assert change > 1e-5
    np.testing.assert_allclose(predicted, f_r, atol=1e-3 * change)
    assert nv == N.shape[0]


# ------------------------------------------------------------------ bad input
def test_off_manifold_point_says_by_how_much(adam):
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain)
    q = point.q.copy()
    q[adam.fmodel.theta_idx_v[0]] += 1e-3
    with pytest.raises(InvalidInputError, match=r"point\.q.*closure error \d\.\d+e-0[34]"):
        linearize(adam, point._replace(q=q))


def test_point_not_at_rest(adam):
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain)
    bad = point._replace(velocity_command=point.velocity_command + 0.1)
    with pytest.raises(InvalidInputError, match="rest state"):
        linearize(adam, bad)


def test_rank_change_has_no_minimal_coordinates(adam):
    """Both arms stretched along x: neither can translate its hand along x, rank 4 -> 3."""
    q = adam.fmodel.neutral()
    with pytest.raises(SingularityError, match=re.escape("rank 3") + ".*generic one"):
        minimal_coordinates(adam, q)
    assert minimal_coordinates(adam, adam.q0).rank == 4


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"servo_gain": [1.0, 2.0]}, "servo_gain"),
        ({"servo_gain": [0.0] * 6}, "servo_gain"),
        ({"internal_force": [np.nan] * 6}, "internal_force"),
    ],
)
def test_bad_operating_point_inputs(adam, kwargs, field):
    args = {"servo_gain": VelocityServo.adam().gain, **kwargs}
    with pytest.raises(InvalidInputError, match=field):
        rest_operating_point(adam, **args)


def test_bad_linearize_inputs(adam):
    gain = VelocityServo.adam().gain
    point = rest_operating_point(adam, gain)
    with pytest.raises(InvalidInputError, match="point"):
        linearize(adam, tuple(point))
    with pytest.raises(InvalidInputError, match="system"):
        linearize("adam", point)
    with pytest.raises(InvalidInputError, match="fd_step"):
        linearize(adam, point, fd_step=0.0)
    with pytest.raises(InvalidInputError, match=r"point\.q"):
        linearize(adam, OperatingPoint(point.q[:3], *point[1:]))


def test_the_urdf_joint_friction_damps_the_linear_model():
    """D holds the slope at rest of the URDF joint friction, c + F_c / v_b (xArm7 example).

    Checked against the nonlinear forward dynamics differenced in v with a step d far
    inside the tanh band v_b: its cubic term leaves (F_c / v_b) (d / v_b)^2 / 3 in the
    slope (about 3e-6 N m s/rad here), times |M^-1 eta| in the velocity block.
    """
    from flexarm.control.config import build_pair, load_config

    pair = build_pair(load_config(REPO_EXAMPLES / "xarm7_friction.toml"))
    system, gain = pair.system, pair.servo.gain
    jd = system.fmodel.joint_dynamics
    point = rest_operating_point(system, gain)
    full = linearize(system, point).full
    nv, th = system.nv, system.fmodel.theta_idx_v
    d = 1e-7  # [rad/s, m/s]
    state = SystemState(system, point.q)
    fd = np.empty((nv, nv))
    for j in range(nv):
        ddq = []
        for sign in (1.0, -1.0):
            v = np.zeros(nv)
            v[j] = sign * d
            state.update(point.q, v)
            tau = gain * (point.velocity_command - v[th])
            ddq.append(forward_dynamics(state, tau, KKTSolver(eps_abs=FD_EPS_ABS)).ddq)
        fd[:, j] = (ddq[0] - ddq[1]) / (2 * d)
    A_vv = full.A[:nv, :nv]
    P = np.linalg.solve(full.M, np.eye(nv))  # |M^-1| bounds |M^-1 eta|
    cubic = (jd.friction / jd.velocity_band).max() * (d / jd.velocity_band) ** 2 / 3
    np.testing.assert_allclose(fd, A_vv, rtol=0, atol=10 * np.abs(P).max() * cubic)
    assert (jd.friction / jd.velocity_band).min() > 10 * gain.max()  # (it is the slope's bulk)
