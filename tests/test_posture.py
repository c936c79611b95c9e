"""Null-space posture task (flexarm.control.laws.posture) on a redundant 7-joint pair.

Two flexible Pandas (example-robot-data, fingers removed) face each other and
hold a 1 kg box between their ``panda_hand_tcp`` frames. Each arm has seven
joints for a six-dimensional hand task, so one self-motion per arm is left to
the posture task. The drift is measured along that self-motion: the component
of :math:`\\theta - \\theta_n` in the null space of the arm's
:math:`J_{bi\\theta}`, recomputed at every sample from the recorded joint
trajectories (independently of the controller's own projector).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from flexarm import FlexibleLinkSpec, make_flexible
from flexarm.control import Experiment, SymmetricHybridController, VelocityServo, run_experiment
from flexarm.control.laws.posture import (
    DEFAULT_POSTURE_GAIN,
    PostureTerm,
    joint_angles,
    posture_task,
)
from flexarm.control.scenario.run import write_csv
from flexarm.cooperative import CooperativeSystem, box_between_hands, combine_urdfs
from flexarm.exceptions import InvalidInputError
from flexarm.model import FlexibleModel
from flexarm.state import SystemState

from .test_urdf_swap import PANDA

PANDA_JOINTS = tuple(f"panda_joint{k}" for k in range(1, 8))
#: Inverse kinematics of the rigid Panda: panda_hand_tcp at (0.5, 0, 0.5) m of its
#: base, the tool z axis along the base's +x; every joint >= 0.2 rad inside its limits.
PANDA_POSTURE = (0.8916, -0.8705, -0.8447, -2.5521, -2.6891, 2.6304, 0.5445)
PANDA_BASES = (
    pin.SE3.Identity(),
    pin.SE3(pin.utils.rotate("z", np.pi), np.array([1.2, 0.0, 0.0])),
)
TRAVEL = 0.05  # [m]
EXPERIMENT = Experiment(
    duration=10.0,
    physics_step=0.003,
    motion_distance=TRAVEL,
    motion_duration=3.0,
    internal_force=10.0,
    internal_moment=0.0,
)
#: Velocity servos: Lambda = 100^2 * 0.2 * 1 = 2000 N m s/rad, armature 0.1 kg m^2.
SERVO = VelocityServo(np.full(14, 100.0), np.full(14, 0.2), np.full(14, 1.0), np.full(14, 1e-5))


def panda_flexible_urdf() -> str:
    root = etree.parse(str(PANDA)).getroot()
    for el in list(root):
        if el.tag in ("link", "joint") and "finger" in el.get("name", ""):
            root.remove(el)
    specs = [
        FlexibleLinkSpec("panda_link3", 0.3, 500.0, EI_z=700.0, mass=2.0, damping_ratio=0.05),
        FlexibleLinkSpec("panda_link5", 0.35, 300.0, damping_ratio=0.05),
    ]
    return make_flexible(etree.tostring(root).decode(), specs)


def build_panda_pair() -> CooperativeSystem:
    """Two flexible Pandas at :data:`PANDA_POSTURE` holding a 1 kg box (hands facing)."""
    urdf = panda_flexible_urdf()
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], PANDA_BASES))
    q0 = probe.neutral()
    for prefix in ("arm1_", "arm2_"):
        for name, angle in zip(PANDA_JOINTS, PANDA_POSTURE, strict=True):
            q0[probe.model.joints[probe.model.getJointId(prefix + name)].idx_q] = angle
    hands = ("arm1_panda_hand_tcp", "arm2_panda_hand_tcp")
    obj = box_between_hands(probe.model, q0, hands, 1.0, (0.2, 0.1, 0.1))
    armature = {p + n: 0.1 for p in ("arm1_", "arm2_") for n in PANDA_JOINTS}
    return CooperativeSystem(
        [urdf, urdf], PANDA_BASES, ("panda_hand_tcp",) * 2, obj, q0, armature=armature
    )


@pytest.fixture(scope="module")
def panda_pair() -> CooperativeSystem:
    return build_panda_pair()


@pytest.fixture(scope="module")
def runs(panda_pair):
    return {
        gain: run_experiment(panda_pair, "integral", replace(EXPERIMENT, posture_gain=gain), SERVO)
        for gain in (None, 0.0)
    }


def self_motion_drift(system, result) -> np.ndarray:
    """``(N, 2)``: per arm, the null-space part of theta - theta(q0) [rad]."""
    fm = system.fmodel
    nominal = joint_angles(system, system.q0)
    state = SystemState(system)
    out = np.empty((len(result.t), 2))
    for k in range(len(result.t)):
        q = system.q0.copy()
        q[fm.theta_idx_v] = result.theta[k]
        q[fm.e_idx_q] = result.deflections[k] + fm.e_rest
        state.update(q, np.zeros(system.nv))
        for i, arm in enumerate(system.arms):
            cols = np.searchsorted(fm.theta_idx_v, arm.theta_idx_v)
            J = state.J_object[i][:, arm.theta_idx_v]
            null = np.linalg.svd(J)[2][6:]
            out[k, i] = np.linalg.norm(null @ (result.theta[k, cols] - nominal[cols]))
    return out


def test_posture_task_is_on_by_default_for_the_redundant_pair(panda_pair, adam):
    task = posture_task(panda_pair, EXPERIMENT.control_period)
    assert task.active_arms == (0, 1)
    assert task.arm_ranks == (6, 6)
    np.testing.assert_array_equal(task.gain, DEFAULT_POSTURE_GAIN)
    assert not posture_task(adam, 0.015).active  # ADAM: 3 joints, rank 3


def test_posture_holds_the_self_motion_and_leaves_the_task_alone(panda_pair, runs):
    on, off = runs[None], runs[0.0]
    drift_on = self_motion_drift(panda_pair, on)
    drift_off = self_motion_drift(panda_pair, off)
    assert drift_on.max() < 1e-3
    assert drift_off[-1].min() > 20 * drift_on.max()  # the contrast: the elbows sag
    # The task moves the joints well beyond the drift bound (so the measure is not trivial).
    assert np.abs(on.theta - on.theta[0]).max() > 0.02
    # Same internal force and object pose, to 1 % of the target force and of the travel.
    np.testing.assert_allclose(on.column("F_rx"), off.column("F_rx"), atol=0.01 * 10.0)
    np.testing.assert_allclose(on.z[:, :3], off.z[:, :3], atol=0.01 * TRAVEL)
    half_length = 0.1  # [m]: an orientation difference moves the grasp points by this lever
    np.testing.assert_allclose(
        half_length * on.z[:, 3:6], half_length * off.z[:, 3:6], atol=0.01 * TRAVEL
    )
    # Both runs did the experiment.
    np.testing.assert_allclose(on.column("y_a")[-1], TRAVEL, rtol=0.01)


def test_posture_rate_is_in_the_null_space_of_the_task_jacobian(panda_pair):
    rng = np.random.default_rng(7)
    ctrl = SymmetricHybridController(panda_pair, SERVO.gain, [1] * 6 + [0] * 6, 4.0, 0.4, 0.015)
    fm = panda_pair.fmodel
    dv = np.zeros(panda_pair.nv)
    dv[fm.theta_idx_v] = rng.uniform(-0.05, 0.05, fm.n_theta)
    state = SystemState(panda_pair, pin.integrate(panda_pair.model, panda_pair.q0, dv))
    rate = ctrl.posture.rate(state)
    J = ctrl.task_jacobian(state)
    assert np.linalg.norm(rate) > 1e-3
    assert np.linalg.norm(J @ rate) < 1e-12 * np.linalg.norm(J) * np.linalg.norm(rate)
    # And it pulls back: its inner product with the posture error is positive.
    assert rate @ ctrl.posture.error(state) > 0


def test_adam_csv_bit_identical_with_the_task_forced_on(adam, tmp_path):
    short = Experiment(duration=1.5)
    paths = []
    for gain in (0.0, 5.0):
        r = run_experiment(adam, "integral", replace(short, posture_gain=gain))
        paths.append(tmp_path / f"gain{gain}.csv")
        write_csv(r, paths[-1])
    assert paths[0].read_bytes() == paths[1].read_bytes()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"nominal": np.zeros(13)}, "nominal_posture"),
        ({"nominal": [0.0] * 13 + [np.nan]}, "nominal_posture"),
        ({"gain": -1.0}, "posture_gain"),
        ({"gain": np.full(14, 2.0 / 0.015)}, "posture_gain"),
        ({"gain": np.ones(5)}, "posture_gain"),
    ],
)
def test_bad_posture_input(panda_pair, kwargs, field):
    with pytest.raises(InvalidInputError, match=field):
        posture_task(panda_pair, 0.015, **kwargs)
    with pytest.raises(InvalidInputError, match=field):
        SymmetricHybridController(
            panda_pair, SERVO.gain, [1] * 6 + [0] * 6, 4.0, 0.4, 0.015,
            terms=[PostureTerm(**kwargs)],
        )  # fmt: skip


@pytest.mark.parametrize("gain", [-1.0, np.nan, [1.0, -2.0], "high"])
def test_a_bad_posture_gain_is_named_when_the_term_is_made(gain):
    with pytest.raises(InvalidInputError) as err:
        PostureTerm(gain=gain)
    assert err.value.field == "posture_gain"


def test_the_posture_term_is_inactive_where_no_arm_is_redundant(adam, panda_pair):
    ctrl = SymmetricHybridController(
        adam, VelocityServo.adam().gain, [1] * 6 + [0] * 6, 4.0, 0.4, 0.015
    )
    assert ctrl.posture is None and not ctrl.needs_state  # ADAM: nothing computed
    ctrl = SymmetricHybridController(panda_pair, SERVO.gain, [1] * 6 + [0] * 6, 4.0, 0.4, 0.015)
    assert ctrl.posture is not None and ctrl.needs_state
    off = SymmetricHybridController(
        panda_pair, SERVO.gain, [1] * 6 + [0] * 6, 4.0, 0.4, 0.015, terms=[PostureTerm(0.0)]
    )
    assert off.posture is None


def test_custom_nominal_posture_is_the_target(panda_pair):
    nominal = joint_angles(panda_pair, panda_pair.q0) + 0.01
    task = posture_task(panda_pair, 0.015, nominal=nominal)
    np.testing.assert_allclose(task.nominal, nominal, atol=1e-12)
    state = SystemState(panda_pair)
    np.testing.assert_allclose(task.error(state), 0.01, atol=1e-12)
