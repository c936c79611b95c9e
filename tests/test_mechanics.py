"""Single-arm mechanics: static equilibrium and locked-joint natural frequencies.

Expected values come from beam theory (k = 3 EI / l^3, f = sqrt(k/m) / 2 pi,
delta = F l^3 / (3 EI)) and from Newton's law on the ADAM chain written by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

from flexarm import (
    ConvergenceError,
    FlexibleLinkSpec,
    FlexibleModel,
    InvalidInputError,
    make_flexible,
)
from flexarm.adam import PARAMS, adam_arm_model
from flexarm.mechanics import locked_joint_modes, static_equilibrium

G = 9.81

# ------------------------------------------------------- one clamped station
L_BEAM, M_TIP, EI_Y, EI_Z = 0.4, 0.9, 50.0, 80.0
MOUNT_RPY = (0.3, -0.4, 0.5)  # tilt the beam so that world and local axes differ
MOUNT_XYZ = (0.1, -0.2, 0.3)


def station_urdf(length: float, mass: float, rpy=(0.0, 0.0, 0.0), xyz=(0.0, 0.0, 0.0)) -> str:
    """A fixed base, one link of ``length`` with a point ``mass`` at its tip."""
    return f"""<?xml version="1.0"?>
<robot name="station">
  <link name="base"/>
  <joint name="mount" type="fixed">
    <parent link="base"/><child link="beam"/>
    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>
  </joint>
  <link name="beam">
    <inertial>
      <origin xyz="{length} 0 0" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="beam"/><child link="tip"/>
    <origin xyz="{length} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def _station(rpy=MOUNT_RPY, xyz=MOUNT_XYZ, gravity=None) -> FlexibleModel:
    spec = FlexibleLinkSpec("beam", L_BEAM, EI_Y, EI_z=EI_Z)
    xml = make_flexible(station_urdf(L_BEAM, M_TIP, rpy, xyz), [spec])
    return FlexibleModel.from_urdf(xml, gravity=gravity)


@pytest.fixture(scope="module")
def station() -> FlexibleModel:
    return _station()


@pytest.fixture(scope="module")
def R_mount() -> np.ndarray:
    return pin.rpy.rpyToMatrix(*MOUNT_RPY)


def _k(ei: float, length: float = L_BEAM) -> float:
    return 3.0 * ei / length**3


def _tip_position(fm: FlexibleModel, q, frame: str = "tip") -> np.ndarray:
    data = fm.model.createData()
    pin.framesForwardKinematics(fm.model, data, q)
    return data.oMf[fm.frame_id(frame)].translation.copy()


def test_station_has_two_springs_and_no_joints(station):
    assert station.n_e == 2 and station.n_theta == 0
    np.testing.assert_allclose(station.total_mass, M_TIP, rtol=1e-12)


def test_station_natural_frequencies(station):
    modes = locked_joint_modes(station, station.neutral())
    expected = sorted(math.sqrt(_k(ei) / M_TIP) / (2 * math.pi) for ei in (EI_Y, EI_Z))
    np.testing.assert_allclose(modes.frequencies, expected, rtol=5e-3)
    # mass-normalised shapes: phi^T M_ee phi = I with M_ee = m I
    np.testing.assert_allclose(modes.shapes.T @ (M_TIP * modes.shapes), np.eye(2), atol=1e-9)


@pytest.mark.parametrize("L", [0.2, 0.5, 1.0])
@pytest.mark.parametrize("m", [0.1, 2.0])
def test_station_frequency_scales_as_beam_theory(L, m):
    fm = FlexibleModel.from_urdf(
        make_flexible(station_urdf(L, m), [FlexibleLinkSpec("beam", L, EI_Y)])
    )
    f = locked_joint_modes(fm, fm.neutral()).frequencies
    np.testing.assert_allclose(f, [math.sqrt(3 * EI_Y / L**3 / m) / (2 * math.pi)] * 2, rtol=5e-3)


@pytest.mark.parametrize(("axis", "ei"), [(1, EI_Y), (2, EI_Z)])
def test_station_tip_deflection_under_10N(station, R_mount, axis, ei):
    """delta = F l^3 / (3 EI) along the force, for a 10 N force at the tip."""
    F = 10.0
    f_local = np.zeros(3)
    f_local[axis] = F
    wrench = np.r_[R_mount @ f_local, 0.0, 0.0, 0.0]  # world-aligned
    q0 = station.neutral()
    eq = static_equilibrium(station, q0, frame="tip", wrench=wrench, gravity=False)
    delta = F * L_BEAM**3 / (3 * ei)
    expected_e = np.zeros(2)
    expected_e[axis - 1] = delta
    np.testing.assert_allclose(eq.deflections, expected_e, rtol=5e-3, atol=1e-12)
    # the tip moves by delta along the force (world frame)
    moved = _tip_position(station, eq.q) - _tip_position(station, q0)
    np.testing.assert_allclose(moved, delta * R_mount @ (f_local / F), rtol=5e-3, atol=1e-12)
    assert eq.joint_torques.shape == (0,)


def test_station_general_wrench(station, R_mount):
    """Only the force components along the spring axes deflect; a moment does not."""
    rng = np.random.default_rng(8)
    wrench = rng.normal(size=6) * [10, 10, 10, 2, 2, 2]
    eq = static_equilibrium(station, station.neutral(), "tip", wrench, gravity=False)
    f_local = R_mount.T @ wrench[:3]
    np.testing.assert_allclose(
        eq.deflections, [f_local[1] / _k(EI_Y), f_local[2] / _k(EI_Z)], rtol=1e-9
    )


def test_station_wrench_at_another_frame_of_the_tip_body(R_mount):
    """A force at the beam's root frame does not load the spring (it is upstream)."""
    fm = _station()
    wrench = np.r_[R_mount @ [0.0, 10.0, 0.0], 0.0, 0.0, 0.0]
    eq = static_equilibrium(fm, fm.neutral(), "beam", wrench, gravity=False)
    np.testing.assert_allclose(eq.deflections, 0.0, atol=1e-15)


def test_station_gravity_sag_horizontal():
    fm = _station(rpy=(0.0, 0.0, 0.0))
    eq = static_equilibrium(fm, fm.neutral())
    np.testing.assert_allclose(eq.deflections, [0.0, -M_TIP * G / _k(EI_Z)], rtol=1e-9, atol=1e-15)
    assert eq.deflections[1] < 0


def test_station_gravity_sag_tilted(station, R_mount):
    eq = static_equilibrium(station, station.neutral())
    g_local = R_mount.T @ [0.0, 0.0, -G]
    np.testing.assert_allclose(
        eq.deflections, [M_TIP * g_local[1] / _k(EI_Y), M_TIP * g_local[2] / _k(EI_Z)], rtol=1e-9
    )


def test_station_gravity_option_of_the_model():
    fm = _station(rpy=(0.0, 0.0, 0.0), gravity=(0.0, -3.0, 0.0))
    eq = static_equilibrium(fm, fm.neutral())
    np.testing.assert_allclose(eq.deflections, [-M_TIP * 3.0 / _k(EI_Y), 0.0], atol=1e-15)


def test_gravity_and_wrench_superpose(station):
    rng = np.random.default_rng(9)
    wrench = np.r_[rng.normal(size=3) * 10, 0.0, 0.0, 0.0]
    both = static_equilibrium(station, station.neutral(), "tip", wrench).deflections
    only_g = static_equilibrium(station, station.neutral()).deflections
    only_w = static_equilibrium(station, station.neutral(), "tip", wrench, gravity=False)
    np.testing.assert_allclose(both, only_g + only_w.deflections, rtol=1e-9, atol=1e-15)


# ------------------------------------------------------------------- ADAM
M3, M5, MH = 0.7, 0.5, 0.3  # Table 1 lumped masses, assumed hand mass
K3 = 3 * 288.1 / 0.359**3  # Table 1
K5 = 3 * 100.8 / 0.394**3


@pytest.fixture(scope="module")
def arm() -> FlexibleModel:
    return adam_arm_model()


def _adam_q(fm: FlexibleModel, theta) -> np.ndarray:
    q = fm.neutral()
    model = fm.model
    for name, t in zip(("joint2", "joint4", "joint6"), theta, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = t
    return q


def _e_index(fm: FlexibleModel, link: str, axis: str) -> int:
    """Position in the deflection vector e of the spring of ``link`` along ``axis``."""
    (i,) = [i for i, s in enumerate(fm.springs) if s.link == link and s.axis == axis]
    return i


def test_adam_params_are_the_ones_used_here():
    # the hand-statics below assume these values; if they change, so must the test
    assert (PARAMS.value("link3_mass"), PARAMS.value("link5_mass")) == (M3, M5)
    assert PARAMS.value("hand_mass") == MH
    assert tuple(PARAMS.value("gravity")) == (0.0, 0.0, -G)


def test_adam_gravity_sag_from_newtons_law(arm):
    """Joint axes vertical: the z spring of station i carries the weight beyond it.

    Newton on the hand + station 5: k5 e_z5 = -(m5 + mh) g.
    Newton on everything beyond joint 2's link root: k3 e_z3 = -(m3 + m5 + mh) g.
    The y springs lie in the horizontal plane and carry nothing.
    """
    rng = np.random.default_rng(10)
    for _ in range(4):
        theta = rng.uniform(-math.pi, math.pi, 3)
        eq = static_equilibrium(arm, _adam_q(arm, theta))
        e = eq.deflections
        np.testing.assert_allclose(e[_e_index(arm, "link5", "z")], -(M5 + MH) * G / K5, rtol=1e-9)
        np.testing.assert_allclose(
            e[_e_index(arm, "link3", "z")], -(M3 + M5 + MH) * G / K3, rtol=1e-9
        )
        np.testing.assert_allclose(e[_e_index(arm, "link3", "y")], 0.0, atol=1e-15)
        np.testing.assert_allclose(e[_e_index(arm, "link5", "y")], 0.0, atol=1e-15)
        assert e[_e_index(arm, "link3", "z")] < 0 and e[_e_index(arm, "link5", "z")] < 0
        # the joint angles are held, gravity exerts no torque about vertical axes
        np.testing.assert_array_equal(eq.q[arm.theta_idx_v], _adam_q(arm, theta)[arm.theta_idx_v])
        np.testing.assert_allclose(eq.joint_torques, 0.0, atol=1e-12)


def test_adam_grasp_sag_is_the_sum_of_the_station_sags(arm):
    q0 = _adam_q(arm, (0.3, -0.8, 0.4))
    eq = static_equilibrium(arm, q0)
    drop = _tip_position(arm, eq.q, "grasp") - _tip_position(arm, q0, "grasp")
    expected = -(M3 + M5 + MH) * G / K3 - (M5 + MH) * G / K5
    np.testing.assert_allclose(drop, [0.0, 0.0, expected], rtol=1e-9, atol=1e-15)


def test_adam_hand_force_and_holding_torques(arm):
    """A force f at the grasp: k e = f along each spring axis; tau = -(z x r) . f."""
    theta = np.array([0.4, -1.1, 0.7])
    f = np.array([3.0, -4.0, 5.0])
    wrench = np.r_[f, 0.0, 0.0, 0.0]
    eq = static_equilibrium(arm, _adam_q(arm, theta), "grasp", wrench)
    e = eq.deflections
    # link frames: link3 rotated by theta2, link5 by theta2 + theta4 about z
    a3, a5 = theta[0], theta[0] + theta[1]
    y3 = np.array([-math.sin(a3), math.cos(a3), 0.0])
    y5 = np.array([-math.sin(a5), math.cos(a5), 0.0])
    np.testing.assert_allclose(e[_e_index(arm, "link3", "y")], f @ y3 / K3, rtol=1e-9)
    np.testing.assert_allclose(e[_e_index(arm, "link5", "y")], f @ y5 / K5, rtol=1e-9)
    np.testing.assert_allclose(
        e[_e_index(arm, "link3", "z")], (f[2] - (M3 + M5 + MH) * G) / K3, rtol=1e-9
    )
    np.testing.assert_allclose(
        e[_e_index(arm, "link5", "z")], (f[2] - (M5 + MH) * G) / K5, rtol=1e-9
    )
    # holding torques from the deflected geometry: tau_i = -(z x (p_grasp - p_i)) . f
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, eq.q)
    p_grasp = data.oMf[arm.frame_id("grasp")].translation
    z = np.array([0.0, 0.0, 1.0])
    names = ("joint2", "joint4", "joint6")
    tau = {
        n: -np.cross(z, p_grasp - data.oMi[arm.model.getJointId(n)].translation) @ f for n in names
    }
    for n in names:
        iv = arm.model.joints[arm.model.getJointId(n)].idx_v
        col = int(np.nonzero(arm.theta_idx_v == iv)[0][0])
        np.testing.assert_allclose(eq.joint_torques[col], tau[n], rtol=1e-9, atol=1e-12)


def test_adam_locked_modes_from_hand_built_mass_matrix(arm):
    """M_ee by hand: the z block [[m3+m5+mh, m5+mh],[m5+mh, m5+mh]]; the y block has
    the same masses with the coupling scaled by cos(theta4) (angle between y3 and y5)."""
    theta = (0.2, 0.9, -0.5)
    modes = locked_joint_modes(arm, _adam_q(arm, theta))
    mb, mt = M5 + MH, M3 + M5 + MH
    c = math.cos(theta[1])
    K = np.diag([K3, K5])
    w2 = np.r_[
        scipy.linalg.eigh(K, np.array([[mt, mb], [mb, mb]]), eigvals_only=True),
        scipy.linalg.eigh(K, np.array([[mt, mb * c], [mb * c, mb]]), eigvals_only=True),
    ]
    np.testing.assert_allclose(modes.frequencies, np.sort(np.sqrt(w2)) / (2 * math.pi), rtol=5e-3)
    assert np.all(np.diff(modes.frequencies) >= 0)


# ------------------------------------------------------------ error paths
def test_convergence_error_when_iterations_run_out(arm):
    q = _adam_q(arm, (0.1, 0.2, 0.3))
    with pytest.raises(ConvergenceError):
        static_equilibrium(arm, q, max_iter=1)
    # started at the solution, one iteration is enough
    eq = static_equilibrium(arm, q)
    again = static_equilibrium(arm, eq.q, max_iter=1)
    assert again.iterations == 1
    np.testing.assert_allclose(again.deflections, eq.deflections, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"frame": "grasp"}, "wrench"),
        ({"wrench": np.zeros(6)}, "wrench"),
        ({"frame": "grasp", "wrench": np.zeros(5)}, "wrench"),
        ({"frame": "grasp", "wrench": [0, 0, np.nan, 0, 0, 0]}, "wrench"),
        ({"frame": "nowhere", "wrench": np.zeros(6)}, "frame"),
    ],
)
def test_static_equilibrium_bad_wrench_or_frame(arm, kwargs, field):
    with pytest.raises(InvalidInputError) as info:
        static_equilibrium(arm, arm.neutral(), **kwargs)
    assert info.value.field == field
    assert str(info.value).startswith(field)


@pytest.mark.parametrize("func", [static_equilibrium, locked_joint_modes])
@pytest.mark.parametrize(
    "bad_q", [np.zeros(3), np.full(7, np.nan), np.zeros((7, 7))], ids=["short", "nan", "matrix"]
)
def test_bad_q(arm, func, bad_q):
    with pytest.raises(InvalidInputError) as info:
        func(arm, bad_q)
    assert info.value.field == "q"


@pytest.mark.parametrize("func", [static_equilibrium, locked_joint_modes])
def test_rigid_model_has_nothing_to_solve(func):
    rigid = adam_arm_model(flexible=False)
    with pytest.raises(InvalidInputError) as info:
        func(rigid, rigid.neutral())
    assert "spring" in str(info.value)
