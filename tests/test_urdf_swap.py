"""make_flexible: the URDF swap on ADAM and on example-robot-data robots.

Every expected value is computed independently of flexarm: kinematics and
masses from Pinocchio on the *rigid* URDF (or straight from its XML with lxml),
stiffness from 3 EI / l^3.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from lxml import etree

from flexarm import (
    FlexarmError,
    FlexibleLinkSpec,
    FlexibleModel,
    InvalidSpecError,
    URDFError,
    load_specs,
    make_flexible,
)
from flexarm.cli import main as cli_main
from flexarm.mechanics import static_equilibrium
from flexarm.urdf_swap import FLEXARM_TAG, read_flexarm_element

REPO = Path(__file__).resolve().parents[1]
ADAM_URDF = REPO / "urdf" / "adam_arm.urdf"
GRAVITY = np.array([0.0, 0.0, -9.81])  # Pinocchio's default, the models below keep it
UNIT = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": [0.0, 0.0, 1.0]}


def _erd_share() -> Path:
    import cmeel

    share = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share"
    if not (share / "example-robot-data").is_dir():  # pragma: no cover
        pytest.skip("example-robot-data is not installed under cmeel.prefix")
    return share


SHARE = _erd_share()
ROBOTS = SHARE / "example-robot-data" / "robots"
PANDA = ROBOTS / "panda_description" / "urdf" / "panda.urdf"
UR5 = ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"

# Table 1 of the paper, and arbitrary but plausible values for the other robots.
CASES = {
    "adam": (
        ADAM_URDF,
        [
            FlexibleLinkSpec("link3", 0.359, 288.1, GJ=224.32, mass=0.7, damping_ratio=0.02),
            FlexibleLinkSpec("link5", 0.394, 100.8, GJ=78.54, mass=0.5, damping_ratio=0.02),
        ],
    ),
    # ADAM again, with a tip before the child joint, swapped axes and a partial mass.
    "adam_variant": (
        ADAM_URDF,
        [
            FlexibleLinkSpec("link3", 0.3, 288.1, EI_z=150.0, tip=(0.45, 0.0, 0.0)),
            FlexibleLinkSpec("link5", 0.394, 100.8, mass=0.3, axes=("z", "y")),
        ],
    ),
    "panda": (
        PANDA,
        [
            FlexibleLinkSpec("panda_link3", 0.3, 500.0, EI_z=700.0, mass=2.0, damping_ratio=0.01),
            FlexibleLinkSpec("panda_link5", 0.35, 300.0),
        ],
    ),
    # UR5 links run along their local z: bend along x and y.
    "ur5": (
        UR5,
        [
            FlexibleLinkSpec("upper_arm_link", 0.425, 2000.0, mass=6.0, axes=("x", "y")),
            FlexibleLinkSpec("forearm_link", 0.39, 1000.0, axes=("y", "x"), damping_ratio=0.05),
        ],
    ),
}


@dataclass
class Case:
    name: str
    rigid_path: Path
    specs: list
    xml: str
    rigid: pin.Model
    fm: FlexibleModel
    tree: etree._Element


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request) -> Case:
    path, specs = CASES[request.param]
    xml = make_flexible(path, specs)
    return Case(
        name=request.param,
        rigid_path=path,
        specs=specs,
        xml=xml,
        rigid=pin.buildModelFromUrdf(str(path)),
        fm=FlexibleModel.from_urdf(xml),
        tree=etree.parse(str(path)).getroot(),
    )


# ------------------------------------------------------------------ helpers
def _random_rigid_q(model: pin.Model, rng) -> np.ndarray:
    q = pin.neutral(model)
    for j in model.joints[1:]:
        if j.nq == 1:
            lo = max(model.lowerPositionLimit[j.idx_q], -math.pi)
            hi = min(model.upperPositionLimit[j.idx_q], math.pi)
            q[j.idx_q] = rng.uniform(lo, hi)
        elif j.nq == 2:  # continuous joint: (cos, sin)
            a = rng.uniform(-math.pi, math.pi)
            q[j.idx_q : j.idx_q + 2] = (math.cos(a), math.sin(a))
        else:  # pragma: no cover
            raise NotImplementedError(j.shortname())
    return q


def _map_q(rigid: pin.Model, flex: pin.Model, q_rigid) -> np.ndarray:
    """The flexible configuration with the rigid joint values (by name), zero deflection."""
    q = pin.neutral(flex)
    for jid in range(1, rigid.njoints):
        jr = rigid.joints[jid]
        jf = flex.joints[flex.getJointId(rigid.names[jid])]
        assert jf.nq == jr.nq
        q[jf.idx_q : jf.idx_q + jf.nq] = q_rigid[jr.idx_q : jr.idx_q + jr.nq]
    return q


def _urdf_masses(tree) -> dict[str, float]:
    out = {}
    for link in tree.findall("link"):
        m = link.find("inertial/mass")
        out[link.get("name")] = float(m.get("value")) if m is not None else 0.0
    return out


def _mass_beyond(tree, link: str) -> float:
    """Mass of every link strictly downstream of ``link`` (from the rigid XML)."""
    masses = _urdf_masses(tree)
    children: dict[str, list[str]] = {}
    for j in tree.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    total, stack = 0.0, list(children.get(link, []))
    while stack:
        name = stack.pop()
        total += masses[name]
        stack += children.get(name, [])
    return total


def _tip_mass(tree, spec) -> float:
    return _urdf_masses(tree)[spec.link] if spec.mass is None else spec.mass


def _body_frame(model: pin.Model, link: str) -> int:
    return model.getFrameId(link, pin.FrameType.BODY)


# ------------------------------------------------------------- the structure
def test_nv_and_nq_grow_by_two_per_flexible_link(case):
    n = len(case.specs)
    assert case.fm.nv == case.rigid.nv + 2 * n
    assert case.fm.nq == case.rigid.nq + 2 * n
    assert case.fm.n_e == 2 * n
    assert case.fm.n_theta == case.rigid.nv


def test_every_original_joint_keeps_type_and_limits(case):
    r, f = case.rigid, case.fm.model
    for jid in range(1, r.njoints):
        name = r.names[jid]
        assert f.existJointName(name), name
        jr, jf = r.joints[jid], f.joints[f.getJointId(name)]
        assert jf.shortname() == jr.shortname(), name
        sl_r, sl_f = slice(jr.idx_q, jr.idx_q + jr.nq), slice(jf.idx_q, jf.idx_q + jf.nq)
        np.testing.assert_array_equal(f.lowerPositionLimit[sl_f], r.lowerPositionLimit[sl_r])
        np.testing.assert_array_equal(f.upperPositionLimit[sl_f], r.upperPositionLimit[sl_r])
        sv_r, sv_f = slice(jr.idx_v, jr.idx_v + jr.nv), slice(jf.idx_v, jf.idx_v + jf.nv)
        np.testing.assert_array_equal(f.effortLimit[sv_f], r.effortLimit[sv_r])
        np.testing.assert_array_equal(f.velocityLimit[sv_f], r.velocityLimit[sv_r])


def test_zero_deflection_kinematics_of_every_original_frame(case):
    rng = np.random.default_rng(20240602)
    r, f = case.rigid, case.fm.model
    rd, fd = r.createData(), f.createData()
    frames = [(fr.name, fr.type) for fr in r.frames]
    for _ in range(5):
        qr = _random_rigid_q(r, rng)
        qf = _map_q(r, f, qr)
        pin.framesForwardKinematics(r, rd, qr)
        pin.framesForwardKinematics(f, fd, qf)
        for name, ftype in frames:
            assert f.existFrame(name, ftype), (name, ftype)
            np.testing.assert_allclose(
                fd.oMf[f.getFrameId(name, ftype)].homogeneous,
                rd.oMf[r.getFrameId(name, ftype)].homogeneous,
                atol=1e-12,
                rtol=0,
                err_msg=f"{case.name}: frame {name}",
            )


def test_total_mass_is_preserved(case):
    urdf_total = sum(_urdf_masses(case.tree).values())
    rigid_total = sum(inertia.mass for inertia in case.rigid.inertias)
    flex_total = sum(inertia.mass for inertia in case.fm.model.inertias)
    np.testing.assert_allclose(rigid_total, urdf_total, rtol=1e-12)
    np.testing.assert_allclose(flex_total, urdf_total, rtol=1e-12)


def test_lumped_mass_sits_at_the_tip_and_the_rest_stays_on_the_root(case):
    """The body moved by both springs carries the tip mass, centred at the tip."""
    rng = np.random.default_rng(7)
    r, f = case.rigid, case.fm.model
    rd, fd = r.createData(), f.createData()
    qr = _random_rigid_q(r, rng)
    pin.framesForwardKinematics(r, rd, qr)
    pin.framesForwardKinematics(f, fd, _map_q(r, f, qr))
    masses = _urdf_masses(case.tree)
    for spec in case.specs:
        outer = max((s for s in case.fm.springs if s.link == spec.link), key=lambda s: s.idx_v)
        jid = f.getJointId(outer.joint)
        np.testing.assert_allclose(f.inertias[jid].mass, _tip_mass(case.tree, spec), rtol=1e-12)
        oMlink = rd.oMf[_body_frame(r, spec.link)]
        if spec.tip is None:
            (child,) = [
                j for j in case.tree.findall("joint") if j.find("parent").get("link") == spec.link
            ]
            expected = rd.oMf[r.getFrameId(child.get("name"))].translation
        else:
            expected = oMlink.act(np.asarray(spec.tip))
        np.testing.assert_allclose(fd.oMi[jid].act(f.inertias[jid].lever), expected, atol=1e-12)
        # The rigid root keeps the rest of the link's mass.
        root_mass = f.inertias[f.frames[_body_frame(f, spec.link)].parentJoint].mass
        rigid_root = r.inertias[r.frames[_body_frame(r, spec.link)].parentJoint].mass
        np.testing.assert_allclose(
            rigid_root - root_mass, _tip_mass(case.tree, spec), rtol=1e-9, atol=1e-12
        )
        assert masses[spec.link] >= _tip_mass(case.tree, spec)


def _axes(case, spec):
    """The deflection axes the URDF holds (a spec's ``None`` resolves to the default)."""
    (written,) = [s for s in case.fm.links if s.link == spec.link]
    assert spec.axes in (None, written.axes)
    return written.axes


def test_springs_translate_the_tip_along_the_link_axes(case):
    """Unit deflection of each spring moves its tip by R_link @ axis (rigid FK)."""
    rng = np.random.default_rng(11)
    r, f = case.rigid, case.fm.model
    rd, fd = r.createData(), f.createData()
    qr = _random_rigid_q(r, rng)
    pin.framesForwardKinematics(r, rd, qr)
    q0 = _map_q(r, f, qr)
    for spec in case.specs:
        tip_frame = f.getFrameId(f"{spec.link}_tip", pin.FrameType.BODY)
        pin.framesForwardKinematics(f, fd, q0)
        p0 = fd.oMf[tip_frame].translation.copy()
        R = rd.oMf[_body_frame(r, spec.link)].rotation
        springs = [s for s in case.fm.springs if s.link == spec.link]
        assert [s.axis for s in springs] == list(_axes(case, spec))
        for s in springs:
            q = q0.copy()
            q[s.idx_q] = 1e-3
            pin.framesForwardKinematics(f, fd, q)
            np.testing.assert_allclose(
                fd.oMf[tip_frame].translation - p0, 1e-3 * (R @ UNIT[s.axis]), atol=1e-12
            )
            np.testing.assert_allclose(fd.oMf[tip_frame].rotation, R, atol=1e-12)


def test_spring_stiffness_is_3EI_over_l3(case):
    for spec in case.specs:
        springs = [s for s in case.fm.springs if s.link == spec.link]
        axes = _axes(case, spec)
        ei = {axes[0]: spec.EI_y, axes[1]: spec.EI_z}
        for s in springs:
            k = 3.0 * ei[s.axis] / spec.length**3
            np.testing.assert_allclose(s.stiffness, k, rtol=1e-12)
            np.testing.assert_allclose(case.fm.K[s.idx_v, s.idx_v], k, rtol=1e-12)
            m = _tip_mass(case.tree, spec)
            np.testing.assert_allclose(
                s.damping, 2 * spec.damping_ratio * math.sqrt(k * m), rtol=1e-12, atol=0
            )


def test_gravity_deflects_the_springs_the_right_way(case):
    """k e = (mass carried by the spring) * (g . spring axis), signs and magnitude.

    The spring axis comes from the rigid model's orientation of the link; the
    carried mass (tip mass + everything downstream of the link) from the XML.
    """
    rng = np.random.default_rng(3)
    r, f = case.rigid, case.fm.model
    rd = r.createData()
    n_signs = 0
    for _ in range(4):
        qr = _random_rigid_q(r, rng)
        pin.framesForwardKinematics(r, rd, qr)
        eq = static_equilibrium(case.fm, _map_q(r, f, qr))
        for spec in case.specs:
            R = rd.oMf[_body_frame(r, spec.link)].rotation
            carried = _tip_mass(case.tree, spec) + _mass_beyond(case.tree, spec.link)
            for s in (s for s in case.fm.springs if s.link == spec.link):
                e = eq.q[s.idx_q]
                g_along = GRAVITY @ (R @ UNIT[s.axis])
                np.testing.assert_allclose(
                    e, carried * g_along / s.stiffness, rtol=1e-9, atol=1e-15
                )
                if abs(g_along) > 0.05 * 9.81:
                    assert np.sign(e) == np.sign(g_along), (case.name, s.joint, e, g_along)
                    n_signs += 1
    if case.name.startswith("adam"):  # vertical joints: only the out-of-plane axis sags
        assert n_signs == 4 * len(case.specs)
    else:
        assert n_signs >= 4


def test_meshes_still_load(case):
    rng = np.random.default_rng(5)
    r, f = case.rigid, case.fm.model
    kind = pin.GeometryType.VISUAL
    g_r = pin.buildGeomFromUrdf(r, str(case.rigid_path), kind, package_dirs=[str(SHARE)])
    g_f = pin.buildGeomFromUrdfString(f, case.xml, kind, package_dirs=[str(SHARE)])
    assert g_f.ngeoms == g_r.ngeoms > 0
    by_name = {g.name: g for g in g_f.geometryObjects}
    for g in g_r.geometryObjects:
        assert by_name[g.name].meshPath == g.meshPath
        if g.meshPath and g.meshPath not in ("BOX", "CYLINDER", "SPHERE", "CAPSULE"):
            assert Path(g.meshPath).is_file(), g.meshPath
    # and they sit where they did on the rigid arm
    qr = _random_rigid_q(r, rng)
    rd, fd = r.createData(), f.createData()
    grd, gfd = g_r.createData(), g_f.createData()
    pin.updateGeometryPlacements(r, rd, g_r, grd, qr)
    pin.updateGeometryPlacements(f, fd, g_f, gfd, _map_q(r, f, qr))
    for i, g in enumerate(g_r.geometryObjects):
        j = g_f.getGeometryId(g.name)
        np.testing.assert_allclose(
            gfd.oMg[j].homogeneous, grd.oMg[i].homogeneous, atol=1e-12, err_msg=g.name
        )


def test_rigid_input_is_not_modified(case):
    rigid = pin.buildModelFromUrdf(str(case.rigid_path))
    assert rigid.nv == case.rigid.nv
    make_flexible(case.rigid_path, case.specs)
    assert etree.tostring(etree.parse(str(case.rigid_path)).getroot()) == etree.tostring(case.tree)


# ---------------------------------------------------------------- round trip
@pytest.fixture(scope="module")
def written(tmp_path_factory):
    path, specs = CASES["panda"]
    out = tmp_path_factory.mktemp("roundtrip") / "panda_flex.urdf"
    xml = make_flexible(path, specs, output=out)
    return out, xml, specs


def test_written_file_is_the_returned_xml(written):
    out, xml, _ = written
    assert out.read_text() == xml


def test_flexarm_element_round_trip(written):
    out, _, specs = written
    tree = etree.parse(str(PANDA)).getroot()
    fm = FlexibleModel.from_urdf(out)
    assert [s.link for s in fm.links] == [s.link for s in specs]
    for back, spec in zip(fm.links, specs, strict=True):
        assert back.length == spec.length
        assert back.EI_y == spec.EI_y and back.EI_z == spec.EI_z
        assert spec.axes in (None, back.axes) and back.damping_ratio == spec.damping_ratio
        assert back.GJ == spec.GJ and back.tip == spec.tip
        assert back.mass == _tip_mass(tree, spec)
    expected_k, expected_c = [], []
    for spec in specs:
        m = _tip_mass(tree, spec)
        for ei in (spec.EI_y, spec.EI_z):
            k = 3 * ei / spec.length**3
            expected_k.append(k)
            expected_c.append(2 * spec.damping_ratio * math.sqrt(k * m))
    np.testing.assert_allclose(np.diag(fm.K)[fm.e_idx_v], expected_k, rtol=1e-12)
    np.testing.assert_allclose(np.diag(fm.C)[fm.e_idx_v], expected_c, rtol=1e-12)
    K_offdiag = fm.K - np.diag(np.diag(fm.K))
    assert not K_offdiag.any()
    np.testing.assert_array_equal(fm.e_rest, np.zeros(4))
    # The same data straight from the XML of the file.
    specs_back, records, couplings = read_flexarm_element(out.read_text())
    assert couplings == []
    assert [r.stiffness for r in records] == [s.stiffness for s in fm.springs]
    assert specs_back == list(fm.links)


def test_yourdfpy_drops_the_flexarm_element(written, tmp_path):
    """Why the library appends <flexarm> with lxml after yourdfpy has written the robot.

    Loading a flexible URDF with yourdfpy and writing it again loses the element
    (and with it the springs), so the element cannot be built inside yourdfpy.
    """
    out, xml, _ = written
    assert etree.fromstring(xml.encode()).find(FLEXARM_TAG) is not None
    robot = yourdfpy.URDF.load(str(out), build_scene_graph=False, load_meshes=False)
    again = tmp_path / "again.urdf"
    robot.write_xml_file(str(again))
    root = etree.parse(str(again)).getroot()
    assert root.tag == "robot" and root.find("link") is not None
    assert root.find(FLEXARM_TAG) is None
    assert FlexibleModel.from_urdf(again).n_e == 0


# ------------------------------------------------------------------ bad input
@pytest.fixture
def out(tmp_path):
    return tmp_path / "out.urdf"


def _flex_from_files(urdf, spec_path, output):
    return make_flexible(urdf, load_specs(spec_path), output=output)


def _check(exc, *needles):
    assert isinstance(exc, FlexarmError)
    message = str(exc)
    for needle in needles:
        assert needle in message, (needle, message)


def test_error_classes_are_flexarm_errors():
    assert issubclass(InvalidSpecError, FlexarmError)
    assert issubclass(URDFError, FlexarmError)


def test_unknown_link(out):
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [FlexibleLinkSpec("link4", 0.3, 100.0)], output=out)
    _check(info.value, "link", "'link4'")
    assert info.value.field == "link" and info.value.value == "link4"
    assert not out.exists()


def test_link_without_child_joint(out):
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [FlexibleLinkSpec("grasp", 0.05, 100.0)], output=out)
    _check(info.value, "link", "'grasp'", "0 child joints")
    assert not out.exists()


def test_link_with_several_child_joints(out):
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(PANDA, [FlexibleLinkSpec("panda_hand", 0.05, 100.0)], output=out)
    _check(info.value, "link", "'panda_hand'", "3 child joints")
    assert not out.exists()


def test_one_bad_link_among_good_ones_writes_nothing(out):
    out.write_text("previous content")
    specs = [FlexibleLinkSpec("link3", 0.359, 288.1), FlexibleLinkSpec("nope", 0.3, 1.0)]
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, specs, output=out)
    _check(info.value, "link", "'nope'")
    assert out.read_text() == "previous content"


def test_mass_larger_than_the_link_mass(out):
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [FlexibleLinkSpec("link3", 0.359, 288.1, mass=0.9)], output=out)
    _check(info.value, "mass", "0.9", "0.7")
    assert info.value.field == "mass"
    assert not out.exists()


def test_massless_link_without_mass(out):
    # grasp has no child joint; base_link has one child but no mass to lump
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [FlexibleLinkSpec("base_link", 0.1, 1.0)], output=out)
    _check(info.value, "mass", "base_link")
    assert not out.exists()


SPEC_TEMPLATE = """
[[link]]
link = "link3"
length = {length}
EI = {EI}
mass = {mass}
"""


@pytest.mark.parametrize(
    ("field", "values"),
    [
        ("length", {"length": "0.0"}),
        ("length", {"length": "-0.359"}),
        ("length", {"length": "nan"}),
        ("EI", {"EI": "0.0"}),
        ("EI", {"EI": "-288.1"}),
        ("EI", {"EI": "nan"}),
        ("EI", {"EI": "inf"}),
        ("mass", {"mass": "0.0"}),
        ("mass", {"mass": "-0.7"}),
        ("mass", {"mass": "nan"}),
    ],
)
def test_bad_number_in_spec_file(tmp_path, out, field, values):
    fields = {"length": "0.359", "EI": "288.1", "mass": "0.7", **values}
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TEMPLATE.format(**fields))
    with pytest.raises(InvalidSpecError) as info:
        _flex_from_files(ADAM_URDF, spec_path, out)
    _check(info.value, field, values[field])
    assert not out.exists()


@pytest.mark.parametrize(
    ("field", "value"),
    [("length", 0.0), ("length", math.nan), ("EI_y", -1.0), ("EI_z", math.nan), ("mass", 0.0)],
)
def test_bad_number_in_python_spec(out, field, value):
    kwargs = {"link": "link3", "length": 0.359, "EI_y": 288.1, "mass": 0.7, field: value}
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [FlexibleLinkSpec(**kwargs)], output=out)
    _check(info.value, field, repr(value))
    assert not out.exists()


def test_typo_in_spec_file_field(tmp_path, out):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(
        SPEC_TEMPLATE.format(length="0.359", EI="288.1", mass="0.7").replace("EI =", "EJ =")
    )
    with pytest.raises(InvalidSpecError) as info:
        _flex_from_files(ADAM_URDF, spec_path, out)
    _check(info.value, "EJ", "288.1")
    assert not out.exists()


def test_cli_reports_bad_spec_and_writes_nothing(tmp_path, out, capsys):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TEMPLATE.format(length="-0.359", EI="288.1", mass="0.7"))
    assert cli_main(["make-flexible", str(ADAM_URDF), "--spec", str(spec_path), "-o", str(out)])
    err = capsys.readouterr().err
    assert "length" in err and "-0.359" in err
    assert not out.exists()


MALFORMED = {
    "not_xml": ("this is <not xml", ["not well-formed XML"]),
    "truncated": ('<robot name="r"><link name="a"></robot>', ["not well-formed XML"]),
    "not_a_robot": ('<sdf version="1.6"><model name="m"/></sdf>', ["sdf", "robot"]),
    "no_links": ('<robot name="r"/>', ["no links"]),
    "joint_without_child": (
        '<robot name="r"><link name="link3"/>'
        '<joint name="j" type="fixed"><parent link="link3"/></joint></robot>',
        ["'j'", "child"],
    ),
}


@pytest.mark.parametrize("kind", sorted(MALFORMED))
def test_malformed_urdf_file(tmp_path, out, kind):
    text, needles = MALFORMED[kind]
    bad = tmp_path / f"{kind}.urdf"
    bad.write_text(text)
    with pytest.raises(URDFError) as info:
        make_flexible(bad, [FlexibleLinkSpec("link3", 0.359, 288.1)], output=out)
    _check(info.value, str(bad), *needles)
    assert not out.exists()


@pytest.mark.parametrize("kind", ["not_a_robot", "no_links", "truncated"])
def test_malformed_urdf_text(out, kind):
    text, needles = MALFORMED[kind]
    with pytest.raises(URDFError) as info:
        make_flexible(text, [FlexibleLinkSpec("link3", 0.359, 288.1)], output=out)
    _check(info.value, *needles)
    assert not out.exists()


def test_missing_urdf_file(tmp_path, out):
    missing = tmp_path / "missing.urdf"
    with pytest.raises(URDFError) as info:
        make_flexible(missing, [FlexibleLinkSpec("link3", 0.359, 288.1)], output=out)
    _check(info.value, str(missing))
    assert not out.exists()


def test_no_specs_or_wrong_objects(out):
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [], output=out)
    _check(info.value, "specs", "[]")
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [{"link": "link3"}], output=out)
    _check(info.value, "specs[0]", "'link3'")
    assert not out.exists()


def test_same_link_twice(out):
    spec = FlexibleLinkSpec("link3", 0.359, 288.1)
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(ADAM_URDF, [spec, spec], output=out)
    _check(info.value, "link", "link3")
    assert not out.exists()


def test_name_clash_with_an_existing_link(out):
    text = ADAM_URDF.read_text().replace('<link name="grasp"/>', '<link name="link3_tip"/>')
    text = text.replace('<child link="grasp"/>', '<child link="link3_tip"/>')
    with pytest.raises(InvalidSpecError) as info:
        make_flexible(text, [FlexibleLinkSpec("link3", 0.359, 288.1)], output=out)
    _check(info.value, "link3_tip")
    assert not out.exists()


def test_flexible_output_is_valid_for_yourdfpy():
    path, specs = CASES["adam"]
    robot = yourdfpy.URDF.load(
        io.BytesIO(make_flexible(path, specs).encode()),
        build_scene_graph=False,
        load_meshes=False,
    )
    names = {j.name for j in robot.robot.joints}
    assert {"joint2", "joint4", "joint6", "grasp_joint"} <= names
    assert sum(j.type == "prismatic" for j in robot.robot.joints) == 4
