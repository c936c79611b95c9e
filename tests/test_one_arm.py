"""One arm from its URDF and spec (flexarm/one_arm.py), against ADAM's own builder.

The ADAM arm is both: ``urdf/adam_arm.urdf`` with ``urdf/adam_arm_spec.toml``
(what ``flexarm info URDF --spec SPEC`` builds) and :func:`flexarm.adam.adam_arm_model`
(generated from the parameters, what ``flexarm info`` builds); their locked-joint
modes agree to rounding. The modal damping is checked on a single clamped station,
where each mode is one spring and its ratio the spec's by definition.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm.adam import PARAMS, adam_arm_model
from flexarm.clamped_link import _urdf as clamped_urdf
from flexarm.mechanics import locked_joint_modes, static_equilibrium
from flexarm.one_arm import OneArm, urdf_link_masses
from flexarm.spec import FlexibleLinkSpec, load_specs

REPO = Path(__file__).resolve().parents[1]
ADAM_URDF = REPO / "urdf" / "adam_arm.urdf"
POSTURE = dict(zip(PARAMS.value("joint_names"), PARAMS.value("posture_arm1"), strict=True))


@pytest.fixture(scope="module")
def adam_one_arm():
    return OneArm(ADAM_URDF, tuple(load_specs(REPO / "urdf" / "adam_arm_spec.toml")), POSTURE)


@pytest.mark.parametrize("model", ["paper", "beam2"])
def test_adam_from_urdf_and_spec_has_adams_modes(adam_one_arm, model):
    fm = adam_one_arm.model(model)
    table, _ = adam_one_arm.locked_modes(fm)
    ref = adam_arm_model(model=model)
    q_ref = ref.neutral()
    q_ref[ref.theta_idx_v] = PARAMS.value("posture_arm1")
    f_ref = locked_joint_modes(ref, static_equilibrium(ref, q_ref).q).frequencies
    # The spec file and the parameters give the same numbers; eigh of equal matrices.
    np.testing.assert_allclose(table.frequencies, f_ref, rtol=1e-9)
    assert table.case == "locked" and table.shapes.shape == (fm.nv, f_ref.size)


def test_posture_sets_the_named_joints_only(adam_one_arm):
    fm = adam_one_arm.model()
    q = adam_one_arm.configuration(fm, {"joint4": 0.3})
    j4 = fm.model.joints[fm.model.getJointId("joint4")].idx_q
    assert q[j4] == 0.3 and np.count_nonzero(q) == 1


def test_station_mass_is_the_urdf_links_when_the_spec_leaves_it_out():
    spec = FlexibleLinkSpec("link3", 0.359, 288.1)  # no mass: the whole link's moves
    arm = OneArm(ADAM_URDF, (spec,))
    (station,) = arm.station_specs()
    model = pin.buildModelFromUrdf(str(ADAM_URDF))  # Pinocchio's own reading of the URDF
    body = model.getJointId("joint2")  # link3 is joint2's body
    assert station.mass == pytest.approx(model.inertias[body].mass, rel=1e-15)
    assert urdf_link_masses(ADAM_URDF)["link3"] == station.mass


def test_locked_modes_damping_is_the_spec_ratio_on_one_station(tmp_path):
    """One clamped station: two uncoupled springs, each mode's zeta = c / 2 sqrt(k m)."""
    spec = FlexibleLinkSpec("rod", 0.4, 300.0, EI_z=500.0, mass=0.8, damping_ratio=0.03)
    path = tmp_path / "rod.urdf"
    path.write_text(clamped_urdf(spec, spec.mass))
    arm = OneArm(path, (spec,), gravity=(0.0, 0.0, 0.0))
    fm = arm.model()
    table, _ = arm.locked_modes(fm)
    np.testing.assert_allclose(table.damping_ratios, [0.03, 0.03], rtol=1e-12)
    f = np.sqrt(np.array(spec.stiffness) / spec.mass) / (2 * np.pi)
    np.testing.assert_allclose(table.frequencies, f, rtol=1e-12)
    assert table.kinds == ("oscillatory", "oscillatory")
