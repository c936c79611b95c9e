"""The link models' chains (flexarm.links.chains) through make_flexible and FlexibleModel."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from flexarm import FlexibleModel, InvalidSpecError, make_flexible
from flexarm.adam import PARAMS
from flexarm.adam.arm import adam_arm_model, adam_arm_specs, adam_rigid_urdf
from flexarm.spec import FlexibleLinkSpec
from flexarm.urdf_swap import read_flexarm_element

VARIANTS = [("beam", 10), ("beam2", 10), ("precise", 3), ("precise", 8)]


@pytest.fixture(scope="module")
def arms():
    return {(m, n): adam_arm_model(model=m, segments=n) for m, n in [("paper", 10), *VARIANTS]}


def _posture(fm, rng):
    q = fm.neutral()
    q[fm.theta_idx_v] = rng.uniform(-2.0, 2.0, fm.n_theta)
    return q


def _joint_inertia(fm, q):
    M = pin.crba(fm.model, fm.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    return M[np.ix_(fm.theta_idx_v, fm.theta_idx_v)]


def test_undeformed_rigid_body_inertia_is_the_same_in_every_beam_model(arms):
    """Rod + point mass + rest: the joints see the same inertia, mass and COM in each model."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        th = rng.uniform(-2.0, 2.0, 3)
        ref = None
        for key in VARIANTS:
            fm = arms[key]
            q = fm.neutral()
            q[fm.theta_idx_v] = th
            data = fm.model.createData()
            com = pin.centerOfMass(fm.model, data, q)
            got = (_joint_inertia(fm, q), com, fm.total_mass)
            if ref is None:
                ref = got
                continue
            np.testing.assert_allclose(got[0], ref[0], rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(got[1], ref[1], rtol=1e-12, atol=1e-14)
            assert got[2] == pytest.approx(ref[2], rel=1e-13)
    # The same total mass as the rigid arm (and the paper's lumped arm).
    rigid = adam_arm_model(flexible=False)
    assert arms[("paper", 10)].total_mass == pytest.approx(rigid.total_mass, rel=1e-13)
    assert arms[VARIANTS[0]].total_mass == pytest.approx(rigid.total_mass, rel=1e-13)


def _tip_pose(fm, link, q):
    data = fm.model.createData()
    pin.framesForwardKinematics(fm.model, data, q)
    root = data.oMf[fm.frame_id(link)]
    return root.actInv(data.oMf[fm.frame_id(f"{link}_tip")])


@pytest.mark.parametrize("link", ["link3", "link5"])
def test_beam_tip_turns_three_halves_delta_over_l(arms, link):
    """The pivot at l/3 turns the tip by phi = 3 delta / (2 l) (cantilever under a tip force)."""
    fm = arms[("beam", 10)]
    spec = next(s for s in fm.links if s.link == link)
    (spring,) = [s for s in fm.springs if s.link == link and s.axis == "y"]
    q0 = fm.neutral()
    p0 = _tip_pose(fm, link, q0).translation
    h = 1e-6
    q = q0.copy()
    q[spring.idx_q] = h
    pose = _tip_pose(fm, link, q)
    delta = (pose.translation - p0)[1]
    phi = pin.log3(pose.rotation)[2]
    assert delta == pytest.approx(2 * spec.length / 3 * h, rel=1e-6)
    assert phi / delta == pytest.approx(3 / (2 * spec.length), rel=1e-6)
    # The spring gives the cantilever's tip-force stiffness 3EI/l^3.
    k_tip = spring.stiffness / (2 * spec.length / 3) ** 2
    assert k_tip == pytest.approx(3 * spec.EI_y / spec.length**3, rel=1e-12)


def test_beam2_stiffness_is_the_inverse_tip_compliance(arms):
    fm = arms[("beam2", 10)]
    assert fm.coupled
    for spec in fm.links:
        for plane, EI in (("y", spec.EI_y), ("z", spec.EI_z)):
            joints = [f"{spec.link}_flex_{plane}", f"{spec.link}_slope_{plane}"]
            idx = [next(s.idx_v for s in fm.springs if s.joint == j) for j in joints]
            K = fm.K[np.ix_(idx, idx)]
            l = spec.length
            compliance = np.array([[l**3 / 3, l**2 / 2], [l**2 / 2, l]]) / EI
            np.testing.assert_allclose(K @ compliance, np.eye(2), atol=1e-12)
            # Damping is stiffness proportional (one beta per plane).
            C = fm.C[np.ix_(idx, idx)]
            np.testing.assert_allclose(C, (C[0, 0] / K[0, 0]) * K, rtol=1e-12)


def test_only_beam2_is_coupled(arms):
    for key, fm in arms.items():
        assert fm.coupled == (key[0] == "beam2")


@pytest.mark.parametrize("key", VARIANTS)
def test_tip_deflections_measure_the_tip(arms, key):
    """tip_deflections: tip displacement in the root frame along y and z, for any model."""
    fm = arms[key]
    rng = np.random.default_rng(5)
    q = _posture(fm, rng)
    q[fm.e_idx_q] = 1e-3 * rng.standard_normal(fm.n_e)
    got = fm.tip_deflections(q)
    for i, spec in enumerate(fm.links):
        p = (
            _tip_pose(fm, spec.link, q).translation
            - _tip_pose(fm, spec.link, fm.neutral()).translation
        )
        np.testing.assert_allclose(got[2 * i : 2 * i + 2], p[1:], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("key", [("paper", 10), *VARIANTS])
def test_tip_deflection_rows_are_tip_deflections_per_row(arms, key):
    """The batch over a run's configurations (the scenario's report) is the per-q value."""
    fm = arms[key]
    rng = np.random.default_rng(8)
    qs = []
    for _ in range(4):
        q = _posture(fm, rng)
        q[fm.e_idx_q] = 1e-3 * rng.standard_normal(fm.n_e)
        qs.append(q)
    np.testing.assert_array_equal(
        fm.tip_deflection_rows(np.array(qs)), [fm.tip_deflections(q) for q in qs]
    )


def test_paper_tip_deflections_are_the_spring_coordinates(arms):
    fm = arms[("paper", 10)]
    q = fm.neutral()
    q[fm.e_idx_q] = np.random.default_rng(1).standard_normal(fm.n_e) * 1e-3
    np.testing.assert_array_equal(fm.tip_deflections(q), fm.deflections(q))


def test_paper_model_ignores_rod_data():
    """Rod data never changes the paper model's URDF (bit for bit)."""
    plain = adam_arm_specs()
    with_rod = [
        dataclasses.replace(s, diameter=PARAMS.value(f"{s.link}_diameter"), density=7850.0)
        for s in plain
    ]
    assert make_flexible(adam_rigid_urdf(), with_rod) == make_flexible(adam_rigid_urdf(), plain)


@pytest.mark.parametrize("key", VARIANTS)
def test_flexarm_element_round_trip(arms, key):
    fm = arms[key]
    links, springs, couplings = read_flexarm_element(fm.urdf)
    specs = adam_arm_specs(model=key[0], segments=key[1])
    assert [s.link for s in links] == [s.link for s in specs]
    for back, spec in zip(links, specs, strict=True):
        assert back.model == spec.model and back.diameter == spec.diameter
        assert back.density == spec.density
        assert (back.segments == spec.segments) or spec.model != "precise"
    assert len(springs) == fm.n_e
    assert len(couplings) == (4 if key[0] == "beam2" else 0)
    expected_e = {"beam": 2, "beam2": 4, "precise": 3 * key[1]}[key[0]]
    assert fm.n_e == 2 * expected_e


def test_make_flexible_model_override_and_errors(tmp_path):
    specs = adam_arm_specs(model="beam")
    out = make_flexible(adam_rigid_urdf(), specs, model="precise", segments=2)
    fm = FlexibleModel.from_urdf(out)
    assert {s.model for s in fm.links} == {"precise"} and fm.n_e == 2 * 3 * 2
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(adam_rigid_urdf(), specs, model="timoshenko")
    assert info.value.field == "model" and "timoshenko" in str(info.value)
    # A rod heavier than the link's URDF mass (no mass given in the spec).
    heavy = FlexibleLinkSpec("link3", 0.359, 288.1, mass_per_length=5.0, model="beam")
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(adam_rigid_urdf(), [heavy])
    assert info.value.field == "mass" and "heavier" in str(info.value)


LINK_ALONG_Y = """<robot name="y_arm">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="arm"><inertial><origin xyz="0 0.4 0"/><mass value="1.0"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <joint name="j2" type="fixed"><parent link="arm"/><child link="hand"/>
    <origin xyz="0 0.4 0"/></joint>
  <link name="hand"/>
</robot>"""


@pytest.mark.parametrize("model", ["paper", "beam", "precise"])
def test_default_axes_are_perpendicular_to_the_link(model):
    spec = FlexibleLinkSpec("arm", 0.3, 50.0, diameter=0.01, model=model, segments=2)
    fm = FlexibleModel.from_urdf(make_flexible(LINK_ALONG_Y, [spec]))
    assert fm.links[0].axes == ("x", "z")


def test_an_axial_bending_axis_is_refused():
    spec = FlexibleLinkSpec("arm", 0.3, 50.0, axes=("y", "z"))
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(LINK_ALONG_Y, [spec])
    assert info.value.field == "axes" and "'y'" in str(info.value) and "axial" in str(info.value)
