"""The section-6 experiment with flexible joints 2, 4, 6 on both ADAM arms (docs/flexible-joints.md).

The pair is ``conftest.joint_pair``: 2000 N m/rad, 2 N m s/rad, the ``beam`` link
model (the paper model's point masses leave a flexible joint's link side without
inertia). What each test compares against:

* the statics of the laws (eq. 29 and its integral variant) in the planar case,
  where the rigid-joint pair meets them to 1e-8 (gravity off: the beam rods' sag
  couples the out-of-plane statics in, 0.6 % off the formula with rigid joints);
* the spring's statics: a massless rotor at rest carries the motor torque, k e = -tau;
* the rigid-joint pair, which stiff joints approach as 1/k (a first-order perturbation);
* the closed forms of the sweep's model and the modal character.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from flexarm.adam.system import adam_system
from flexarm.control import Experiment, run_experiment
from flexarm.control.outputs.summary import format_summary, summarize
from flexarm.control.scenario.linear_loop import modal_analysis
from flexarm.control.scenario.run_setup import prepare_run
from flexarm.control.scenario.sample_loop import run_samples
from flexarm.control.scenario.servo import VelocityServo
from flexarm.control.sweep.grid import SweepGrid, parse_axis
from flexarm.control.sweep.runner import make_point
from flexarm.control.sweep.systems import ModelKey, build_system
from flexarm.exceptions import FlexarmWarning, InvalidInputError
from flexarm.integrator import SemiImplicitEuler
from flexarm.joint_spec import FlexibleJointSpec

EXP = Experiment()
RATIO = EXP.K_hp / (1.0 + EXP.K_hp)
#: A hold (no motion) of 3 s: the squeeze's step has settled to below 1e-5 of itself by
#: 2 s (measured on this pair, both laws), so 1e-3 tests the statics, not the transient.
HOLD = dataclasses.replace(EXP, duration=3.0, motion_distance=0.0)


def _without_gravity(system):
    """``system`` with gravity off (its model changed in place; restore after use)."""
    g = system.model.gravity.linear.copy()
    system.model.gravity.linear[:] = 0.0
    return g


def _with_sensors(system, sensors):
    from flexarm.cooperative import CooperativeSystem

    clone = object.__new__(CooperativeSystem)
    clone.__dict__.update(system.__dict__)
    clone.link_side_sensors = sensors
    return clone


# ------------------------------------------------------------ statics
@pytest.fixture(scope="module")
def planar_holds(joint_pair):
    """3 s holds without gravity: the paper law (link-side sensors) and the integral law."""
    g = _without_gravity(joint_pair)
    try:
        paper = run_experiment(_with_sensors(joint_pair, (True, True)), "paper", HOLD)
        integral = run_experiment(joint_pair, "integral", HOLD)
        paper_motor = run_experiment(joint_pair, "paper", HOLD)
    finally:
        joint_pair.model.gravity.linear[:] = g
    return paper, integral, paper_motor


def test_both_laws_settle_at_their_statics(planar_holds, joint_pair):
    """The paper law at K_hp/(1+K_hp) of the target, the integral law at the target: 1e-3."""
    paper, integral, _ = planar_holds
    for r, ratio in ((paper, RATIO), (integral, 1.0)):
        np.testing.assert_allclose(r.column("F_rx")[-1], ratio * EXP.internal_force, rtol=1e-3)
        np.testing.assert_allclose(r.column("N_rz")[-1], ratio * EXP.internal_moment, rtol=1e-3)
    # The joints did carry the squeeze: their springs twisted by more than 1e-4 rad.
    springs = [s.idx_q for s in joint_pair.fmodel.joint_springs]
    assert np.abs(integral.configurations[-1][springs]).max() > 1e-4


def test_the_motor_side_law_settles_where_its_measured_kinematics_put_it(planar_holds):
    """Without link-side sensors the paper law's statics move with the measured kinematics.

    Its force is read with the motor-side geometry, a twist of 1e-4 to 1e-3 rad away
    from the link's: the squeeze stays within 1e-3, the moment (a lever-arm quantity,
    the squeeze times the twisted hands' offset) within a few 1e-3; it converges to
    the statics as 1/k (test_stiff_joints_converge_to_rigid_joints_as_one_over_k).
    """
    paper, _, motor = planar_holds
    np.testing.assert_allclose(motor.column("F_rx")[-1], paper.column("F_rx")[-1], rtol=1e-3)
    dev = abs(motor.column("N_rz")[-1] / paper.column("N_rz")[-1] - 1.0)
    assert 1e-4 < dev < 1e-2


def test_the_run_starts_at_rest_and_the_summary_reports_each_joint_spring(joint_pair):
    """The section-6 run (gravity, motion): rest at t = 0, each spring's peak deflection."""
    exp = dataclasses.replace(EXP, duration=4.0)
    r = run_experiment(joint_pair, "paper", exp)
    assert r.rest.periods > 0 and r.rest.velocity < exp.rest_tolerance
    assert np.max(np.abs(r.theta_dot[0])) < exp.rest_tolerance
    s = summarize(joint_pair, r, exp)
    fm = joint_pair.fmodel
    names = [f"arm{a}_joint{j}" for a in (1, 2) for j in (2, 4, 6)]
    assert list(s.joint_deflection) == names
    for name, spring in zip(names, fm.joint_springs, strict=True):
        assert s.joint_deflection[name] == np.max(np.abs(r.configurations[:, spring.idx_q]))
        assert s.joint_deflection[name] > 1e-5
    assert "peak joint-spring deflection" in format_summary(s)
    # At rest the massless rotor passes the motor torque to the spring: k e = -tau, tau the
    # servo's with the command held at the last sample. The run is not exactly at rest
    # (|theta_dot| ~ 3e-4 rad/s a second after the motion): the motor side's residual
    # (its armature's acceleration, the spring's damping) is of the servo's share in that
    # motion, Lambda |theta_dot|, per joint.
    gain = VelocityServo.adam().gain
    tau = gain * (r.command[-2] - r.theta_dot[-1])
    e = r.configurations[-1][[sp.idx_q for sp in fm.joint_springs]]
    k = np.array([sp.stiffness for sp in fm.joint_springs])
    theta = list(fm.theta_idx_v)
    motor = [theta.index(fm.model.joints[fm.model.getJointId(n)].idx_v) for n in names]
    bound = (gain * np.abs(r.theta_dot[-1]))[motor]
    assert np.all(np.abs(k * e + tau[motor]) <= bound)
    assert np.all(np.abs(k * e) > 10 * bound)  # the check has power


# ------------------------------------------------------------ stiff joints
def _implicit_run(system, duration=0.6):
    """The paper law's run with implicit springs (so the rigid and stiff runs share the step)."""
    exp = dataclasses.replace(EXP, duration=duration)
    s = prepare_run(system, "paper", exp)
    integ = SemiImplicitEuler(
        system, exp.physics_step, beta=exp.baumgarte_beta, implicit_springs=True
    )
    return run_samples(
        system, s.law, s.desired, s.q0, s.servo_gain, integ, s.n_sub, True,
        rest_periods=s.rest_periods, rest_tolerance=s.rest_tolerance,
    )  # fmt: skip


def test_stiff_joints_converge_to_rigid_joints_as_one_over_k():
    """Internal force and object path against the rigid-joint pair: the error x 1/10 per decade.

    A spring k perturbs the rigid-joint solution at first order in 1/k (twist tau/k,
    and the law's measured kinematics off by as much), so the error ratio between
    decades is 10 (1 + O(1/k)): measured 9.9-10.05 at 1e5, 1e6, 1e7 N m/rad; 5 %.
    """
    rigid = _implicit_run(adam_system(model="beam"))
    errors = []
    for k in (1e5, 1e6, 1e7):
        joints = [FlexibleJointSpec(j, k) for j in ("joint2", "joint4", "joint6")]
        log = _implicit_run(adam_system(model="beam", joints=joints))
        errors.append(
            (
                np.max(np.abs(log.h[:, 6:] - rigid.h[:, 6:])),
                np.max(np.abs(log.z[:, :3] - rigid.z[:, :3])),
            )
        )
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    np.testing.assert_allclose(ratios, 10.0, rtol=0.05)
    assert errors[-1, 0] < 1e-3 * EXP.internal_force  # and it is small: 1e-7 N m/rad is rigid


# ------------------------------------------------------------ modes
def test_the_modes_list_the_joint_modes(joint_pair):
    """Locked joints keep the joint springs (the motor held); the motors free list them too.

    ADAM's joints are vertical: out-of-plane bending does not twist them, so that mode
    has no joint share but through the beam rods' gravity sag, which tilts the arms'
    plane by about 1e-2 rad (a coupling of its square: measured 5e-5; bound 1e-3),
    while the in-plane modes carry the joint springs' energy, most of it in some.
    """
    from flexarm.modes import mode_character

    analysis = modal_analysis(joint_pair)
    q0 = analysis.linearization.point.q
    assert analysis.free is not None and "free" in analysis.to_dict()
    for table in (analysis.locked, analysis.free):
        char = mode_character(joint_pair.fmodel, table.shapes, q0)
        osc = [i for i, kind in enumerate(table.kinds) if kind == "oscillatory"]
        shares = np.array([char.joint_share(i) for i in osc])
        assert np.all((shares >= 0.0) & (shares <= 1.0 + 1e-12))
        assert np.sum(shares > 0.5) >= 4  # joint modes (two per arm at least)
        out_of_plane = [
            i
            for i in osc
            if sum(char.share(i, link, "out-of-plane") for link in char.links[:4]) > 0.99
        ]
        assert out_of_plane and all(char.joint_share(i) < 1e-3 for i in out_of_plane)
        assert "joint" in char.label(osc[int(np.argmax(shares))])


# ------------------------------------------------------------ sweeps
def test_a_sweep_makes_a_joint_flexible_by_its_stiffness():
    axis = parse_axis("joint4.stiffness=1000,3000")
    assert axis.values == (1000.0, 3000.0)
    point = make_point({"joint4.stiffness": 3000.0, "K_hp": 0.3})
    assert point.model == ModelKey(joint_stiffness=(("joint4", 3000.0),))
    system = build_system(point.model)
    springs = system.fmodel.joint_springs
    assert [(s.link, s.stiffness) for s in springs] == [
        ("arm1_joint4", 3000.0),
        ("arm2_joint4", 3000.0),
    ]
    # a point without joints keeps the identity journals were written with
    assert "joint_stiffness" not in make_point({"K_hp": 0.3}).identity()
    assert "joint_stiffness" in point.identity()
    for bad in ("joint4.stiffness=-1", "joint4.stiffness=0"):
        with pytest.raises(InvalidInputError) as err:
            SweepGrid.from_args([bad])
        assert err.value.field == "joint4.stiffness"
    with pytest.raises(InvalidInputError):
        ModelKey(joint_stiffness=(("joint3", 1.0),))


def test_a_sweep_point_runs_on_the_flexible_joint():
    from flexarm.control.sweep.runner import run_point

    point = make_point(
        {"joint2.stiffness": 5000.0}, experiment=dataclasses.replace(EXP, duration=0.3)
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlexarmWarning)
        result = run_point(point)
    assert result.metrics.stable
