"""FlexibleModel: index sets, L, K, spring force/energy, armature, input checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import (
    FlexibleLinkSpec,
    FlexibleModel,
    InvalidInputError,
    URDFError,
    make_flexible,
)

REPO = Path(__file__).resolve().parents[1]
ADAM_URDF = REPO / "urdf" / "adam_arm.urdf"
RIGID_JOINTS = ("joint2", "joint4", "joint6")

# Table 1, with different EI_z to tell the axes apart, and a damping ratio.
SPECS = [
    FlexibleLinkSpec("link3", 0.359, 288.1, EI_z=350.0, mass=0.7, damping_ratio=0.02),
    FlexibleLinkSpec("link5", 0.394, 100.8, EI_z=80.0, mass=0.5, damping_ratio=0.05),
]
# Reflected rotor inertias G_r^2 J_m (arbitrary) and one for a spring joint.
ARMATURE = {"joint2": 0.3, "joint4": 0.15, "joint6": 0.05, "link3_flex_y": 0.01}


@pytest.fixture(scope="module")
def flex_xml() -> str:
    return make_flexible(ADAM_URDF, SPECS)


@pytest.fixture(scope="module")
def fm(flex_xml) -> FlexibleModel:
    return FlexibleModel.from_urdf(flex_xml)


@pytest.fixture(scope="module")
def rigid() -> pin.Model:
    return pin.buildModelFromUrdf(str(ADAM_URDF))


def _random_q(fm: FlexibleModel, rng) -> np.ndarray:
    q = fm.neutral()
    q[fm.theta_idx_v] = rng.uniform(-math.pi, math.pi, fm.n_theta)  # nq == nv here
    q[fm.e_idx_q] = rng.uniform(-0.01, 0.01, fm.n_e)
    return q


def _expected_stiffness() -> dict[str, float]:
    """Joint name of each spring -> 3 EI / l^3, from the joint's own prismatic axis."""
    out = {}
    for s in SPECS:
        out[(s.link, "y")] = 3 * s.EI_y / s.length**3
        out[(s.link, "z")] = 3 * s.EI_z / s.length**3
    return out


# --------------------------------------------------------------- index sets
def test_theta_and_e_partition_the_velocity_indices(fm, rigid):
    both = np.concatenate([fm.theta_idx_v, fm.e_idx_v])
    assert sorted(both.tolist()) == list(range(fm.nv))
    assert len(set(both.tolist())) == fm.nv
    assert fm.n_theta == rigid.nv == 3 and fm.n_e == 4


def test_theta_indices_are_the_rigid_joints(fm):
    model = fm.model
    expected = [model.joints[model.getJointId(n)].idx_v for n in RIGID_JOINTS]
    assert sorted(fm.theta_idx_v.tolist()) == sorted(expected)


def test_e_indices_are_the_prismatic_joints(fm):
    model = fm.model
    prismatic_v, prismatic_q = [], []
    for j in model.joints[1:]:
        if j.shortname().startswith("JointModelP"):
            prismatic_v.append(j.idx_v)
            prismatic_q.append(j.idx_q)
    assert sorted(fm.e_idx_v.tolist()) == sorted(prismatic_v)
    assert sorted(fm.e_idx_q.tolist()) == sorted(prismatic_q)


def test_actuation_matrix_picks_the_joint_rates(fm):
    """theta_dot = L^T q_dot, with theta in the order of the rigid joints."""
    rng = np.random.default_rng(1)
    model = fm.model
    order = np.argsort([model.joints[model.getJointId(n)].idx_v for n in RIGID_JOINTS])
    for _ in range(3):
        v = rng.normal(size=fm.nv)
        theta_dot = np.array([v[model.joints[model.getJointId(n)].idx_v] for n in RIGID_JOINTS])
        np.testing.assert_array_equal(fm.L.T @ v, theta_dot[order])
    assert fm.L.shape == (fm.nv, fm.n_theta)
    np.testing.assert_array_equal(fm.L.T @ fm.L, np.eye(fm.n_theta))
    # deflection rates do not reach theta
    v = np.zeros(fm.nv)
    v[fm.e_idx_v] = 1.0
    np.testing.assert_array_equal(fm.L.T @ v, 0.0)


# --------------------------------------------------------------- stiffness
def test_K_is_diagonal_with_the_spring_stiffnesses(fm):
    model = fm.model
    expected = _expected_stiffness()
    K_expected = np.zeros((fm.nv, fm.nv))
    for (link, axis), k in expected.items():
        jid = model.getJointId(f"{link}_flex_{axis}")
        j = model.joints[jid]
        assert j.shortname() == f"JointModelP{axis.upper()}"
        K_expected[j.idx_v, j.idx_v] = k
    np.testing.assert_allclose(fm.K, K_expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(fm.K[np.ix_(fm.theta_idx_v, fm.theta_idx_v)], 0.0)


def test_damping_matrix(fm):
    model = fm.model
    for s in SPECS:
        for axis, ei in zip(("y", "z"), (s.EI_y, s.EI_z), strict=True):
            k = 3 * ei / s.length**3
            iv = model.joints[model.getJointId(f"{s.link}_flex_{axis}")].idx_v
            np.testing.assert_allclose(
                fm.C[iv, iv], 2 * s.damping_ratio * math.sqrt(k * s.mass), rtol=1e-12
            )
    np.testing.assert_array_equal(fm.C - np.diag(np.diag(fm.C)), 0.0)


def test_springs_are_located_in_q_and_v(fm):
    model = fm.model
    for s in fm.springs:
        j = model.joints[model.getJointId(s.joint)]
        assert (s.idx_q, s.idx_v) == (j.idx_q, j.idx_v)
    assert [s.idx_v for s in fm.springs] == sorted(s.idx_v for s in fm.springs)


# ------------------------------------------------------ spring force, energy
def test_spring_energy_is_half_sum_k_e2(fm):
    rng = np.random.default_rng(2)
    q = _random_q(fm, rng)
    model = fm.model
    energy = 0.0
    for (link, axis), k in _expected_stiffness().items():
        energy += 0.5 * k * q[model.joints[model.getJointId(f"{link}_flex_{axis}")].idx_q] ** 2
    np.testing.assert_allclose(fm.spring_energy(q), energy, rtol=1e-12)
    np.testing.assert_allclose(fm.spring_energy(fm.neutral()), 0.0, atol=0)


def test_spring_force_is_minus_gradient_of_energy(fm):
    r"""-K e against central differences of :math:`\tfrac12 e^T K e`.

    The energy is quadratic, so the central difference has no truncation error;
    only the energy's rounding remains, at most :math:`n_e` ulp of
    :math:`\tfrac12 |e|^T |K| |e|` at each of the two points, hence a bound of
    that over h, plus the rounding of the step itself (q + h is h to one ulp of q:
    a relative error ulp(q)/h of the derivative).
    """
    rng = np.random.default_rng(3)
    q = _random_q(fm, rng)
    force = fm.spring_force(q, np.zeros(fm.nv))
    h = 1e-6
    e = np.abs(q[fm.e_idx_q] - fm.e_rest) + h
    K_ee = np.abs(fm.K[np.ix_(fm.e_idx_v, fm.e_idx_v)])
    eps = np.finfo(float).eps
    bound = fm.n_e * eps * 0.5 * float(e @ K_ee @ e) / h + np.abs(force) * eps * np.abs(q) / h
    assert np.max(bound) < 1e-9 * np.max(np.abs(force))  # the check keeps its power
    grad = np.zeros(fm.nv)
    for iq, iv in zip(fm.e_idx_q, fm.e_idx_v, strict=True):
        qp, qm = q.copy(), q.copy()
        qp[iq] += h
        qm[iq] -= h
        grad[iv] = (fm.spring_energy(qp) - fm.spring_energy(qm)) / (2 * h)
    assert np.all(np.abs(force + grad) <= bound), (np.max(np.abs(force + grad)), bound)
    np.testing.assert_array_equal(force[fm.theta_idx_v], 0.0)


def test_spring_force_damping_term(fm):
    rng = np.random.default_rng(4)
    q = fm.neutral()
    v = rng.normal(size=fm.nv)
    np.testing.assert_allclose(fm.spring_force(q, v), -fm.C @ v, rtol=1e-14, atol=0)


def test_deflections_of_a_configuration(fm):
    rng = np.random.default_rng(5)
    q = _random_q(fm, rng)
    np.testing.assert_array_equal(fm.deflections(q), q[fm.e_idx_q])
    np.testing.assert_array_equal(fm.deflections(fm.neutral()), 0.0)


# ----------------------------------------------------------------- armature
def test_armature_is_written_to_the_model(flex_xml):
    fm = FlexibleModel.from_urdf(flex_xml, armature=ARMATURE)
    model = fm.model
    expected = np.zeros(fm.nv)
    for name, value in ARMATURE.items():
        expected[model.joints[model.getJointId(name)].idx_v] = value
    np.testing.assert_array_equal(model.armature, expected)
    # and it enters the mass matrix on the diagonal
    plain = FlexibleModel.from_urdf(flex_xml)
    q = plain.neutral()
    M_arm = pin.crba(model, model.createData(), q)
    M_plain = pin.crba(plain.model, plain.model.createData(), q)
    np.testing.assert_allclose(np.diag(M_arm) - np.diag(M_plain), expected, atol=1e-14)


@pytest.mark.parametrize(
    ("armature", "needle"),
    [
        ({"nope": 0.1}, "'nope'"),
        ({"joint2": -0.1}, "-0.1"),
        ({"joint2": math.nan}, "nan"),
    ],
)
def test_bad_armature(flex_xml, armature, needle):
    with pytest.raises(InvalidInputError) as info:
        FlexibleModel.from_urdf(flex_xml, armature=armature)
    assert "armature" in str(info.value) and needle in str(info.value)


def test_gravity_option(flex_xml):
    fm = FlexibleModel.from_urdf(flex_xml, gravity=(0.0, 1.0, -3.0))
    np.testing.assert_array_equal(fm.model.gravity.linear, [0.0, 1.0, -3.0])
    with pytest.raises(InvalidInputError) as info:
        FlexibleModel.from_urdf(flex_xml, gravity=(0.0, 0.0))
    assert "gravity" in str(info.value)


# ------------------------------------------------------------ rigid URDF
def test_rigid_urdf_loads_with_no_springs(rigid):
    fm = FlexibleModel.from_urdf(ADAM_URDF)
    assert fm.n_e == 0 and fm.springs == () and fm.links == ()
    assert fm.nv == rigid.nv
    np.testing.assert_array_equal(fm.theta_idx_v, np.arange(rigid.nv))
    np.testing.assert_array_equal(fm.K, np.zeros((rigid.nv, rigid.nv)))
    np.testing.assert_array_equal(fm.L, np.eye(rigid.nv))
    assert fm.spring_energy(fm.neutral()) == 0.0
    np.testing.assert_allclose(fm.total_mass, 0.7 + 0.5 + 0.3, rtol=1e-12)


def test_total_mass_of_the_flexible_arm(fm):
    np.testing.assert_allclose(fm.total_mass, 0.7 + 0.5 + 0.3, rtol=1e-12)


def test_urdf_from_path_and_text_agree(flex_xml, tmp_path):
    path = tmp_path / "flex.urdf"
    path.write_text(flex_xml)
    a, b = FlexibleModel.from_urdf(path), FlexibleModel.from_urdf(str(path))
    c = FlexibleModel.from_urdf(flex_xml)
    for m in (b, c):
        np.testing.assert_array_equal(a.K, m.K)
        np.testing.assert_array_equal(a.e_idx_v, m.e_idx_v)
        assert a.links == m.links


def test_spring_record_for_a_missing_joint(flex_xml):
    bad = flex_xml.replace('joint="link5_flex_z"', 'joint="link5_flex_w"')
    with pytest.raises(URDFError) as info:
        FlexibleModel.from_urdf(bad)
    assert "link5_flex_w" in str(info.value)


def test_spring_record_on_an_actuated_joint(flex_xml):
    bad = flex_xml.replace('joint="link5_flex_z"', 'joint="joint4"')
    with pytest.raises(URDFError) as info:
        FlexibleModel.from_urdf(bad)
    assert "joint4" in str(info.value) and "prismatic" in str(info.value)


def test_malformed_flexarm_element(flex_xml):
    bad = flex_xml.replace('stiffness="', 'stiffness="x', 1)
    with pytest.raises(URDFError) as info:
        FlexibleModel.from_urdf(bad)
    assert "flexarm" in str(info.value)


def test_malformed_urdf_text():
    with pytest.raises(URDFError):
        FlexibleModel.from_urdf("<robot name='r'><link name='a'></robot>")


# -------------------------------------------------------------- bad q, v
BAD_Q = {
    "short": lambda n: np.zeros(n - 1),
    "long": lambda n: np.zeros(n + 1),
    "matrix": lambda n: np.zeros((n, 2)),
    "nan": lambda n: np.r_[np.zeros(n - 1), np.nan],
    "inf": lambda n: np.r_[np.inf, np.zeros(n - 1)],
    "text": lambda n: ["a"] * n,
}


@pytest.mark.parametrize("kind", sorted(BAD_Q))
@pytest.mark.parametrize("method", ["check_q", "deflections", "spring_energy", "spring_force"])
def test_bad_q_raises_invalid_input(fm, kind, method):
    q = BAD_Q[kind](fm.nq)
    call = {
        "check_q": lambda: fm.check_q(q),
        "deflections": lambda: fm.deflections(q),
        "spring_energy": lambda: fm.spring_energy(q),
        "spring_force": lambda: fm.spring_force(q, np.zeros(fm.nv)),
    }[method]
    with pytest.raises(InvalidInputError) as info:
        call()
    assert info.value.field == "q"
    assert str(info.value).startswith("q:")


@pytest.mark.parametrize("kind", ["short", "nan"])
def test_bad_v_raises_invalid_input(fm, kind):
    v = BAD_Q[kind](fm.nv)
    with pytest.raises(InvalidInputError) as info:
        fm.spring_force(fm.neutral(), v)
    assert info.value.field == "v"
    with pytest.raises(InvalidInputError):
        fm.check_v(v)


def test_column_vector_q_is_accepted(fm):
    q = fm.neutral()
    np.testing.assert_array_equal(fm.check_q(q.reshape(-1, 1)), q)


def test_unknown_frame(fm):
    with pytest.raises(InvalidInputError) as info:
        fm.frame_id("nowhere")
    assert "nowhere" in str(info.value)
    assert fm.model.frames[fm.frame_id("grasp")].name == "grasp"
