"""What a law is given with flexible joints (flexarm.measurement): the measured configuration.

A law that records what it is given runs on every plant; what it saw is checked
against the measured configuration rebuilt here from the recorded true one (the
joint springs set to rest, forward kinematics of that configuration), and, with
``link_side_sensors``, against the true one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm.contact import ContactParameters
from flexarm.control import Experiment, run_experiment
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario.plants import law_view
from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.measurement import Measurement, unmeasured_springs
from flexarm.state import SystemState
from flexarm.workspace import workspace_position

EXP = dataclasses.replace(Experiment(), duration=0.3)
#: Rounding of the task positions: forward kinematics of a ~1 m chain in float64.
ROUND = 1e-12


class Recorder(SymmetricHybridController):
    """The hybrid law, recording the configuration and task position it is given."""

    needs_state = True  # the loop gives the sampled state on both paths

    def reset(self):
        super().reset()
        self.seen = []

    def command(self, sample):
        if sample.k >= 0:
            self.seen.append((sample.state.q.copy(), sample.z.copy(), sample.theta.copy()))
        return super().command(sample)


def recording(store: list):
    """A ``controller=`` factory: the experiment's own hybrid law, recording, kept in ``store``."""

    def factory(system, gain, exp, law):
        law_object = exp.controller(system, gain, law)
        law_object.__class__ = Recorder  # the same gains and terms, and a record
        store.append(law_object)
        return law_object

    return factory


def _with_sensors(system: CooperativeSystem, sensors) -> CooperativeSystem:
    """A copy of ``system`` whose arms have (or lack) link-side sensors."""
    clone = object.__new__(CooperativeSystem)
    clone.__dict__.update(system.__dict__)
    clone.link_side_sensors = sensors
    return clone


def test_the_measured_configuration_zeroes_the_joint_springs_only(joint_pair):
    m = Measurement(joint_pair)
    fm = joint_pair.fmodel
    assert m.active and m.idx_q.tolist() == sorted(s.idx_q for s in fm.joint_springs)
    rng = np.random.default_rng(5)
    q = joint_pair.q0 + 0.01 * rng.standard_normal(joint_pair.nq)
    v = rng.standard_normal(joint_pair.nv)
    q_m, v_m = m.configuration(q), m.velocity(v)
    np.testing.assert_array_equal(q_m[m.idx_q], 0.0)
    np.testing.assert_array_equal(v_m[m.idx_v], 0.0)
    keep = np.setdiff1d(np.arange(joint_pair.nq), m.idx_q)
    np.testing.assert_array_equal(q_m[keep], q[keep])  # motor angles and link deflections
    # one arm with link-side sensors: only the other arm's springs are unmeasured
    one = _with_sensors(joint_pair, (True, False))
    assert [s.link for s in unmeasured_springs(one)] == [f"arm2_joint{j}" for j in (2, 4, 6)]
    assert not Measurement(_with_sensors(joint_pair, (True, True))).active
    assert law_view(_with_sensors(joint_pair, (True, True)), joint_pair.q0) is None


def test_the_sensors_read_the_true_wrench_in_their_own_frame(joint_pair):
    """f_m = R_m R^T f: in each hand's frame the law reads what the true sensor reads."""
    rng = np.random.default_rng(6)
    m = Measurement(joint_pair)
    q = joint_pair.q0.copy()
    q[m.idx_q] = 0.05 * rng.standard_normal(m.idx_q.size)
    true, seen = SystemState(joint_pair, q), SystemState(joint_pair, m.configuration(q))
    f_h = rng.standard_normal((2, 6))
    f_m = m.hand_wrenches(true, seen, f_h)
    for i in range(2):
        R, R_m = (s.transform_hand_to_world[i].rotation for s in (true, seen))
        np.testing.assert_allclose(R_m.T @ f_m[i, :3], R.T @ f_h[i, :3], atol=1e-14)
        np.testing.assert_allclose(R_m.T @ f_m[i, 3:], R.T @ f_h[i, 3:], atol=1e-14)
    assert np.max(np.abs(f_m - f_h)) > 1e-3  # the twist turns the hands: not the identity


@pytest.mark.parametrize("plant", ["nonlinear-compiled", "nonlinear-python", "compliant", "linear"])
def test_every_plant_gives_the_law_the_measured_configuration(joint_pair, plant):
    name, _, path = plant.partition("-")
    kwargs = {"kernel": path or None, "plant": name}
    if name == "compliant":  # sticky enough to hold the box for the short run
        kwargs["contact"] = ContactParameters(friction_coefficient=5.0)
    laws = []
    r = run_experiment(joint_pair, "paper", EXP, controller=recording(laws), **kwargs)
    seen = laws[-1].seen
    m = Measurement(joint_pair)
    base = getattr(r, "base", r)
    n = len(base.t)
    assert len(seen) == n
    twist = np.max(np.abs(base.configurations[:, m.idx_q]))
    assert twist > 1e-5  # the squeeze twists the springs: the two views differ
    state = SystemState(joint_pair)
    for k in range(n):
        q_seen, z_seen, theta = seen[k]
        q_m = m.configuration(base.configurations[k])
        np.testing.assert_array_equal(q_seen, q_m)
        state.update(q_m, np.zeros(joint_pair.nv))
        z = workspace_position(state).z
        np.testing.assert_allclose(z_seen[:6], z[:6], rtol=0, atol=ROUND)
        np.testing.assert_array_equal(theta, base.theta[k])  # the motor angles, measured


def test_link_side_sensors_give_the_law_the_true_configuration(joint_pair):
    system = _with_sensors(joint_pair, (True, True))
    laws = []
    r = run_experiment(system, "paper", EXP, controller=recording(laws))
    seen = laws[-1].seen
    for k in range(len(r.t)):
        np.testing.assert_array_equal(seen[k][0], r.configurations[k])


def test_a_system_takes_one_or_two_sensor_flags(joint_pair):
    assert joint_pair.link_side_sensors == (False, False)
    with pytest.raises(InvalidInputError) as err:
        CooperativeSystem(
            [joint_pair.urdf] * 2, joint_pair.base_placements, ("grasp", "grasp"),
            joint_pair.object, joint_pair.q0, link_side_sensors=(True,),
        )  # fmt: skip
    assert err.value.field == "link_side_sensors"
