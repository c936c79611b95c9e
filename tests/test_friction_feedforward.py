"""Friction that does not stall the task: feed-forward, K_zi, and the joint-dynamics switch.

Two flexible UR5s (examples/ur5_pair.toml) with 1 N m of Coulomb friction and
viscous damping 10/10/5/5/2/2 N m s/rad on every joint (written into a copy of
the URDF). The same pair with the URDF's joint dynamics switched off is the
reference that reaches the target; friction makes the P-only task loop stop
short; the model-based feed-forward and the K_zi integral bring the object back
to within 1 mm and 2 mrad, the internal wrench within 1 % of its target.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import kernel as fk
from flexarm.control import Experiment, run_experiment
from flexarm.control.config.loader import parse_config, tomllib
from flexarm.control.config.pair import build_pair
from flexarm.exceptions import InvalidInputError
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

REPO = Path(__file__).resolve().parents[1]
DAMPING = (10.0, 10.0, 5.0, 5.0, 2.0, 2.0)  # [N m s/rad], as conftest.ur5_friction_urdf writes
FRICTION = 1.0  # [N m]


@pytest.fixture(scope="module")
def config_data(ur5_friction_urdf):
    assert (ur5_friction_urdf.damping, ur5_friction_urdf.friction) == (DAMPING, FRICTION)
    data = tomllib.loads((REPO / "examples" / "ur5_pair.toml").read_text())
    data["arm"] = [dict(a, urdf=str(ur5_friction_urdf.path)) for a in data["arm"]]
    return data


def _run(data, kernel="auto", **task):
    d = dict(data, task=dict(data["task"], **task))
    cfg = parse_config(d, REPO / "examples")
    pair = build_pair(cfg)
    result = run_experiment(pair.system, cfg.law, cfg.experiment, servo=pair.servo, kernel=kernel)
    return pair, cfg, result


def _final_errors(cfg, result):
    """Position [m] and orientation [rad] error at the end; internal wrench error per part."""
    e_p = np.linalg.norm(result.z[-1, :3] - result.motion_target[-1])
    e_r = np.linalg.norm(pin.log3(pin.exp3(result.z[-1, 3:6]) @ pin.exp3(result.z[0, 3:6]).T))
    target = cfg.experiment.internal_wrench()
    e_f = np.linalg.norm(result.h[-1, 6:9] - target[:3]) / np.linalg.norm(target[:3])
    e_m = np.linalg.norm(result.h[-1, 9:12] - target[3:]) / np.linalg.norm(target[3:])
    return e_p, e_r, e_f, e_m


@pytest.fixture(scope="module")
def runs(config_data):
    return {
        "off": _run(config_data, joint_dynamics=False),
        "plain": _run(config_data),
        "compensated": _run(config_data, friction_feedforward=True, K_zi=5.0),
    }


def test_the_switch_turns_the_urdf_joint_dynamics_off(runs):
    assert runs["off"][0].system.fmodel.joint_dynamics is None
    jd = runs["plain"][0].system.fmodel.joint_dynamics
    np.testing.assert_array_equal(jd.damping, np.tile(DAMPING, 2))
    np.testing.assert_array_equal(jd.friction, FRICTION)


def test_friction_stops_the_p_only_loop_short(runs):
    e_off = _final_errors(*runs["off"][1:])
    e_plain = _final_errors(*runs["plain"][1:])
    assert e_off[0] < 1e-4  # the reference reaches the target [m]
    assert e_plain[0] > 5 * max(e_off[0], 1e-4)  # friction leaves it short


def test_feedforward_and_k_zi_reach_the_target(runs):
    e_p, e_r, e_f, e_m = _final_errors(*runs["compensated"][1:])
    assert e_p <= 1e-3 and e_r <= 2e-3
    assert e_f <= 0.01 and e_m <= 0.01
    assert e_p < _final_errors(*runs["plain"][1:])[0]


def test_the_feedforward_is_the_urdf_friction_of_the_motion(runs):
    pair, cfg, result = runs["compensated"]
    assert np.abs(result.feedforward_torque).max() > 0.5 * FRICTION
    assert not runs["plain"][2].feedforward_torque.any()
    # One sample by hand: c v + F_c tanh(v / v_b), v the position + posture parts.
    ctrl = cfg.experiment.controller(pair.system, pair.servo.gain, cfg.law)
    state = SystemState(pair.system, pair.system.q0)
    meas = ctrl.measure(state, np.zeros((2, 6)))
    z_d = meas.z.copy()
    z_d[:3] += (0.002, -0.001, 0.0005)  # [m]
    out = ctrl.update_measured(meas, ctrl.task_jacobian(state), z_d, np.zeros(12), state=state)
    v = out.position_part + (0.0 if out.posture_part is None else out.posture_part)
    band = pair.system.fmodel.joint_dynamics.velocity_band
    expected = np.tile(DAMPING, 2) * v + FRICTION * np.tanh(v / band)
    np.testing.assert_allclose(out.feedforward_torque, expected, rtol=1e-14, atol=1e-15)


@pytest.mark.skipif(not fk.AVAILABLE, reason="no compiled kernel")
def test_both_paths_apply_the_feedforward_alike(config_data):
    _, _, ck = _run(config_data, "compiled", friction_feedforward=True, K_zi=5.0, duration=0.3)
    _, _, py = _run(config_data, "python", friction_feedforward=True, K_zi=5.0, duration=0.3)
    # The tanh band amplifies rounding by F_c / (v_b Lambda) = 25 per sample.
    np.testing.assert_allclose(ck.z, py.z, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ck.feedforward_torque, py.feedforward_torque, rtol=0, atol=1e-5)


def test_k_zi_is_clamped_by_its_anti_windup_limit():
    from flexarm.adam.system import adam_system
    from flexarm.control import VelocityServo

    pair = adam_system()
    exp = Experiment(K_zi=4.0, K_zi_limit=0.01)
    ctrl = exp.controller(pair, VelocityServo.adam().gain, "integral")
    state = SystemState(pair, closed_chain_equilibrium(pair).q)
    meas = ctrl.measure(state, np.zeros((2, 6)))
    J = ctrl.task_jacobian(state)
    z_d = meas.z.copy()
    z_d[1] += 0.05  # a constant 50 mm error along y [m]
    for k in range(200):
        out = ctrl.update_measured(meas, J, z_d, np.zeros(12))
        integral = out.task_rate[1] - ctrl.K_zp[1] * 0.05
        expected = min(4.0 * exp.control_period * 0.05 * (k + 1), 0.01)
        assert integral == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert ctrl.K_zi[6:].sum() == 0  # force-controlled directions get no position integral
    with pytest.raises(InvalidInputError, match="K_zi_limit"):
        Experiment(K_zi_limit=0.0).controller(pair, VelocityServo.adam().gain)


def test_a_bad_switch_is_named(config_data):
    d = dict(config_data, task=dict(config_data["task"], joint_dynamics="yes"))
    with pytest.raises(InvalidInputError, match=r"task\.joint_dynamics"):
        parse_config(d, REPO / "examples")
    d = dict(config_data, task=dict(config_data["task"], friction_feedforward=1))
    with pytest.raises(InvalidInputError, match=r"task\.friction_feedforward"):
        parse_config(d, REPO / "examples")


# --- The case: two xArm7s, whose URDF carries the damping and friction itself ---------
XARM_DAMPING = (10.0, 10.0, 5.0, 5.0, 5.0, 2.0, 2.0)  # [N m s/rad], xarm7.urdf


@pytest.fixture(scope="module")
def xarm_runs():
    data = tomllib.loads((REPO / "examples" / "xarm7_friction.toml").read_text())
    return {
        "compensated": _run(data),  # the example as shipped: feed-forward and K_zi on
        "plain": _run(data, friction_feedforward=False, K_zi=0.0),
        "off": _run(data, joint_dynamics=False, friction_feedforward=False, K_zi=0.0),
    }


def test_the_xarm7_urdf_carries_its_own_joint_dynamics(xarm_runs):
    jd = xarm_runs["plain"][0].system.fmodel.joint_dynamics
    np.testing.assert_array_equal(jd.damping, np.tile(XARM_DAMPING, 2))
    np.testing.assert_array_equal(jd.friction, FRICTION)


def test_xarm7_friction_stalls_by_millimetres_and_compensation_reaches_the_target(xarm_runs):
    e_off = _final_errors(*xarm_runs["off"][1:])
    e_plain = _final_errors(*xarm_runs["plain"][1:])
    e_p, e_r, e_f, e_m = _final_errors(*xarm_runs["compensated"][1:])
    assert e_off[0] < 1e-4 and e_off[1] < 1e-4  # without joint dynamics: the target [m, rad]
    # The contrast: millimetres short without compensation (3.1 mm, 3.2 mrad measured) ...
    assert e_plain[0] > 2e-3 and e_plain[1] > 2e-3
    # ... at most 1 mm and 2 mrad with it, the internal wrench within 1 % of its target.
    assert e_p <= 1e-3 and e_r <= 2e-3
    assert e_f <= 0.01 and e_m <= 0.01
    assert e_p < 0.1 * e_plain[0]


# --- The term itself (flexarm.control.laws.friction_feedforward) -----------------------------
def test_the_term_is_the_urdf_friction_of_the_motion_and_off_without_joint_dynamics(
    pendulum_pair, adam
):
    """c v + F_c tanh(v / v_b) with the pendulum URDF's own c and F_c, at any motion v."""
    from flexarm.control.laws import FrictionFeedforward
    from flexarm.control.laws.terms import FeedforwardStep, LawSetup

    system = pendulum_pair(damping=0.7, friction=0.3)
    term = FrictionFeedforward()
    term.setup(LawSetup(system, np.ones(12), 0.01, np.ones(2)))
    assert term.active
    band = system.fmodel.joint_dynamics.velocity_band
    v = np.array([0.02, -1.5])  # [rad/s]: inside and far beyond the band
    tau = term.feedforward_torque(FeedforwardStep(None, None, None, None, v))
    np.testing.assert_allclose(tau, 0.7 * v + 0.3 * np.tanh(v / band), rtol=1e-15, atol=0)
    off = FrictionFeedforward()
    off.setup(LawSetup(adam, np.ones(12), 0.01, np.ones(6)))
    assert not off.active  # ADAM has no joint dynamics: the law leaves the term out
