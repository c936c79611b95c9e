"""The controller interface (flexarm.control.laws.interface, flexarm.control.laws.registry).

A law written against the interface (the paper's law re-derived from eqs. 27-29
with NumPy's pseudo-inverse) must run on both physics paths and reproduce the
built-in hybrid controller; a feed-forward torque returned by a law must act
as the servo torque it stands for; the joint limits and the wrist wrenches the
loop gives a law are checked against independent readings.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import Experiment, VelocityServo, run_experiment
from flexarm.control.laws.interface import (
    ControlLaw,
    JointLimits,
    LawOutput,
    SampledLaw,
    hand_wrenches_from_task,
    measure_task,
)
from flexarm.control.laws.registry import CONTROLLERS, make_controller
from flexarm.dynamics import forward_dynamics
from flexarm.exceptions import InvalidInputError
from flexarm.state import SystemState
from flexarm.statics import closed_chain_equilibrium

EXP = dataclasses.replace(Experiment(), duration=0.4, motion_duration=0.3)
PATHS = [False, True] if fk.AVAILABLE else [False]


class PaperLaw(ControlLaw):
    """Eq. (29) in a few lines: pinv position part plus the Lambda^-1 J^T force part."""

    needs_state = False

    def __init__(self, exp: Experiment, servo_gain, feedforward_share: float = 0.0):
        self.control_period = exp.control_period
        self.S = np.asarray(exp.selection)
        self.K_zp, self.K_hp = exp.K_zp, exp.K_hp
        self.gain = np.asarray(servo_gain, dtype=float)
        self.share = feedforward_share  # part of the force rate sent as a torque instead

    def command(self, s):
        ez = s.z_desired - s.z
        ez[3:6] = pin.log3(pin.exp3(s.z_desired[3:6]) @ s.rotation_object_to_world.T)
        eh = s.h_desired - s.h
        J = s.task_jacobian
        rate_z = np.linalg.pinv(J) @ (self.S * self.K_zp * ez)
        rate_h = J.T @ ((1 - self.S) * self.K_hp * eh) / self.gain
        if not self.share:
            return rate_z + rate_h
        # tau = Lambda (c + d - theta_dot) = Lambda (c - theta_dot) + Lambda d
        d = self.share * rate_h
        return LawOutput(rate_z + rate_h - d, self.gain * d)


@pytest.fixture(scope="module")
def pair():
    return adam_system()


@pytest.fixture(scope="module")
def builtin(pair):
    return {c: run_experiment(pair, "paper", EXP, kernel=c) for c in PATHS}


def _kernel_name(compiled):
    return "compiled" if compiled else "python"


@pytest.mark.parametrize("compiled", PATHS)
def test_a_law_written_on_the_interface_reproduces_the_builtin_one(pair, builtin, compiled):
    gain = VelocityServo.adam().gain
    law = PaperLaw(EXP, gain)
    assert isinstance(law, SampledLaw)
    res = run_experiment(pair, "paper", EXP, kernel=_kernel_name(compiled), controller=law)
    ref = builtin[compiled]
    assert res.law == "PaperLaw"
    # Two formulations of one law (SVD pinv vs NumPy's pinv): rounding, amplified
    # by 40 samples of closed loop; the force scale is the 10 N target.
    np.testing.assert_allclose(res.h, ref.h, rtol=0, atol=1e-9 * 10.0)
    np.testing.assert_allclose(res.z, ref.z, rtol=0, atol=1e-12)
    scale = np.max(np.abs(ref.command))
    np.testing.assert_allclose(res.command, ref.command, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("compiled", PATHS)
def test_a_feedforward_torque_acts_as_the_servo_torque_it_replaces(pair, builtin, compiled):
    gain = VelocityServo.adam().gain
    law = PaperLaw(EXP, gain, feedforward_share=0.5)
    res = run_experiment(pair, "paper", EXP, kernel=_kernel_name(compiled), controller=law)
    ref = builtin[compiled]
    np.testing.assert_allclose(res.h, ref.h, rtol=0, atol=1e-9 * 10.0)
    np.testing.assert_allclose(res.z, ref.z, rtol=0, atol=1e-12)


def test_both_paths_give_a_law_the_same_wrist_wrenches(pair):
    seen = {}

    class Recorder(ControlLaw):
        control_period = EXP.control_period

        def __init__(self):
            self.f_h, self.theta = [], []

        def command(self, s):
            self.f_h.append(s.hand_wrenches.copy())
            self.theta.append(s.theta.copy())
            assert s.state is not None and s.limits.names
            return np.zeros(s.theta.size)

    for c in PATHS:
        law = Recorder()
        run_experiment(pair, "paper", EXP, kernel=_kernel_name(c), controller=law)
        seen[c] = (np.array(law.f_h), np.array(law.theta))
    if len(seen) == 2:
        np.testing.assert_allclose(seen[True][0], seen[False][0], rtol=0, atol=1e-8)
        np.testing.assert_allclose(seen[True][1], seen[False][1], rtol=0, atol=1e-10)
    # The squeeze shows in the sensors: hand 1 pushes along the squeeze line.
    assert np.max(np.abs(seen[False][0][-1])) > 1.0


def test_wrist_wrenches_from_the_task_forces_invert_eq5(pair):
    q0 = closed_chain_equilibrium(pair).q
    state = SystemState(pair, q0)
    f_h = np.random.default_rng(3).normal(size=(2, 6)) * 5.0
    meas = measure_task(state, f_h)
    back = hand_wrenches_from_task(state, meas.h, meas.rotation_object_to_world)
    np.testing.assert_allclose(back, f_h, rtol=0, atol=1e-13 * 5.0 * 10)
    # And the wrenches of an actual solve.
    fd = forward_dynamics(state, np.zeros(pair.fmodel.n_theta))
    meas = measure_task(state, fd.f_h)
    back = hand_wrenches_from_task(state, meas.h, meas.rotation_object_to_world)
    scale = max(1.0, np.max(np.abs(fd.f_h)))
    np.testing.assert_allclose(back, fd.f_h, rtol=0, atol=1e-13 * scale)


def test_joint_limits_are_the_urdf_ones(pair):
    limits = JointLimits.from_system(pair)
    root = etree.fromstring(pair.urdf.encode())
    by_name = {j.get("name"): j.find("limit") for j in root.iter("joint")}
    for k, name in enumerate(limits.names):
        el = by_name[name]
        assert limits.lower[k] == float(el.get("lower"))
        assert limits.upper[k] == float(el.get("upper"))
        assert limits.velocity[k] == float(el.get("velocity"))
        assert limits.effort[k] == float(el.get("effort"))


def test_bad_controllers_are_named(pair):
    gain = VelocityServo.adam().gain
    with pytest.raises(InvalidInputError, match="controller"):
        make_controller("nope", pair, gain, EXP)
    with pytest.raises(InvalidInputError, match="importable"):
        make_controller("flexarm.nothing_here:law", pair, gain, EXP)
    with pytest.raises(InvalidInputError, match="controller"):
        make_controller(42, pair, gain, EXP)
    law = PaperLaw(dataclasses.replace(EXP, control_period=0.02), gain)
    with pytest.raises(InvalidInputError, match="control_period"):
        make_controller(law, pair, gain, EXP)

    class Bad(ControlLaw):
        control_period = EXP.control_period

        def command(self, s):
            return np.zeros(3)

    with pytest.raises(InvalidInputError, match=r"controller\.command"):
        run_experiment(pair, "paper", EXP, controller=Bad())
    assert set(CONTROLLERS) >= {"hybrid", "qp"}


def test_a_factory_by_import_path_builds_the_hybrid_law(pair, builtin):
    res = run_experiment(pair, "paper", EXP, controller="flexarm.control.laws.registry:_hybrid")
    compiled = fk.use_kernel(None, pair)  # the path a default run takes (FLEXARM_KERNEL too)
    np.testing.assert_array_equal(res.report, builtin[compiled].report)


@pytest.mark.parametrize("compiled", PATHS)
def test_a_subclass_of_a_trusted_law_is_validated_again(pair, compiled):
    """flexarm's own laws skip as_law_output; an override of their command does not."""
    from flexarm.control.laws.hybrid import SymmetricHybridController
    from flexarm.control.laws.interface import has_trusted_output
    from flexarm.control.laws.qp_law import QPHybridController

    gain = VelocityServo.adam().gain
    assert has_trusted_output(EXP.controller(pair, gain, "paper"))
    assert issubclass(QPHybridController, SymmetricHybridController)
    assert has_trusted_output(QPHybridController.from_experiment(pair, gain, EXP))

    class NaNHybrid(SymmetricHybridController):
        def command(self, sample):
            out = super().command(sample)
            return LawOutput(np.full_like(out.velocity_command, np.nan), None)

    law = EXP.controller(pair, gain, "paper", cls=NaNHybrid)
    assert not has_trusted_output(law)
    with pytest.raises(InvalidInputError, match=r"controller\.command"):
        run_experiment(pair, "paper", EXP, controller=law, kernel=_kernel_name(compiled))
