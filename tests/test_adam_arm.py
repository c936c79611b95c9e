"""The shipped ADAM files, the CLI on them, and the sources of every ADAM parameter."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexarm import FlexibleModel, load_specs
from flexarm.adam import (
    PARAMS,
    REPO_URDF_DIR,
    adam_arm_armature,
    adam_arm_model,
    adam_arm_specs,
    adam_flexible_urdf,
    adam_rigid_urdf,
)
from flexarm.spec import LINK_MODELS

REPO = Path(__file__).resolve().parents[1]
URDF_DIR = REPO / "urdf"

# Table 1 of the reference paper, copied from the paper (not from params.py).
TABLE1 = {
    "link3_length": 0.5,
    "link3_elastic_length": 0.359,
    "link3_diameter": 0.013,
    "link3_EI": 288.1,
    "link3_GJ": 224.32,
    "link3_mass": 0.7,
    "link5_length": 0.5,
    "link5_elastic_length": 0.394,
    "link5_diameter": 0.010,
    "link5_EI": 100.8,
    "link5_GJ": 78.54,
    "link5_mass": 0.5,
}
K3 = 3 * 288.1 / 0.359**3
K5 = 3 * 100.8 / 0.394**3


# ------------------------------------------------------------ shipped files
def test_repo_urdf_dir_is_the_urdf_folder():
    assert REPO_URDF_DIR.resolve() == URDF_DIR.resolve()


def test_shipped_rigid_urdf_equals_a_fresh_generation():
    assert (URDF_DIR / "adam_arm.urdf").read_text() == adam_rigid_urdf(), (
        "urdf/adam_arm.urdf is stale: run `python -m flexarm.adam`"
    )


def test_shipped_flexible_urdf_equals_a_fresh_generation():
    assert (URDF_DIR / "adam_arm_flex.urdf").read_text() == adam_flexible_urdf(), (
        "urdf/adam_arm_flex.urdf is stale: run `python -m flexarm.adam`"
    )


@pytest.fixture(scope="module")
def shipped() -> FlexibleModel:
    return FlexibleModel.from_urdf(URDF_DIR / "adam_arm_flex.urdf")


def test_shipped_springs_are_table1(shipped):
    expected = {
        ("link3", "y"): K3,
        ("link3", "z"): K3,
        ("link5", "y"): K5,
        ("link5", "z"): K5,
    }
    got = {(s.link, s.axis): s.stiffness for s in shipped.springs}
    assert set(got) == set(expected)
    for key, k in expected.items():
        np.testing.assert_allclose(got[key], k, rtol=1e-12)
    np.testing.assert_allclose(K3, 18_680, rtol=1e-3)
    np.testing.assert_allclose(K5, 4_944, rtol=1e-3)
    zeta = PARAMS.value("damping_ratio")
    mass = {"link3": 0.7, "link5": 0.5}
    for s in shipped.springs:
        np.testing.assert_allclose(
            s.damping, 2 * zeta * math.sqrt(s.stiffness * mass[s.link]), rtol=1e-12
        )


def test_adam_geometry_is_the_paper_arm():
    """Planar chain of vertical joints: grasp = sum of the link vectors (by hand)."""
    rigid = pin.buildModelFromUrdf(str(URDF_DIR / "adam_arm.urdf"))
    assert [rigid.names[i] for i in range(1, rigid.njoints)] == ["joint2", "joint4", "joint6"]
    assert all(j.shortname() == "JointModelRZ" for j in rigid.joints[1:])
    data = rigid.createData()
    rng = np.random.default_rng(12)
    l3, l5, lh = 0.5, 0.5, 0.1
    for _ in range(3):
        t = rng.uniform(-math.pi, math.pi, 3)
        pin.framesForwardKinematics(rigid, data, t)
        a = np.cumsum(t)
        expected = sum(
            li * np.array([math.cos(ai), math.sin(ai), 0.0])
            for li, ai in zip((l3, l5, lh), a, strict=True)
        )
        np.testing.assert_allclose(
            data.oMf[rigid.getFrameId("grasp")].translation, expected, atol=1e-12
        )
    np.testing.assert_allclose(
        sum(inertia.mass for inertia in rigid.inertias), 0.7 + 0.5 + 0.3, rtol=1e-12
    )


def test_stations_sit_at_the_link_tips(shipped):
    """The lumped masses are at x = 0.5 m of links 3 and 5; the elastic part ends there."""
    model = shipped.model
    data = model.createData()
    q = shipped.neutral()
    pin.forwardKinematics(model, data, q)
    for link, tip, mass in (("link3", 0.5, 0.7), ("link5", 1.0, 0.5)):
        jid = model.getJointId(f"{link}_flex_z")
        np.testing.assert_allclose(model.inertias[jid].mass, mass, rtol=1e-12)
        np.testing.assert_allclose(
            data.oMi[jid].act(model.inertias[jid].lever), [tip, 0.0, 0.0], atol=1e-12
        )
    spec3, spec5 = shipped.links
    # rigid root + elastic part = link length (Table 1)
    np.testing.assert_allclose(0.141 + spec3.length, TABLE1["link3_length"], rtol=1e-12)
    np.testing.assert_allclose(0.106 + spec5.length, TABLE1["link5_length"], rtol=1e-12)


def test_armature_is_gear_ratio_squared_times_rotor_inertia():
    gr = PARAMS.value("gear_ratio")
    jm = PARAMS.value("rotor_inertia")
    expected = {
        n: g * g * j for n, g, j in zip(("joint2", "joint4", "joint6"), gr, jm, strict=True)
    }
    assert adam_arm_armature() == pytest.approx(expected, rel=1e-12)
    fm = adam_arm_model()
    for name, value in expected.items():
        np.testing.assert_allclose(
            fm.model.armature[fm.model.joints[fm.model.getJointId(name)].idx_v], value, rtol=1e-12
        )
    np.testing.assert_array_equal(fm.model.armature[fm.e_idx_v], 0.0)
    np.testing.assert_allclose(fm.model.gravity.linear, PARAMS.value("gravity"))


# ----------------------------------------------------------------- the CLI
def _make_flexible_cli(flexarm_command, out: Path, *options: str) -> subprocess.CompletedProcess:
    """``flexarm make-flexible urdf/adam_arm.urdf --spec urdf/adam_arm_spec.toml [options] -o out``."""
    proc = subprocess.run(
        [*flexarm_command, "make-flexible", "urdf/adam_arm.urdf", "--spec",
         "urdf/adam_arm_spec.toml", *options, "-o", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def cli_output(tmp_path_factory, flexarm_command) -> Path:
    out = tmp_path_factory.mktemp("cli") / "adam_flex.urdf"
    proc = _make_flexible_cli(flexarm_command, out)
    assert str(out) in proc.stdout
    return out


def test_cli_reproduces_the_shipped_springs(cli_output, shipped):
    fm = FlexibleModel.from_urdf(cli_output)
    assert [(s.joint, s.link, s.axis) for s in fm.springs] == [
        (s.joint, s.link, s.axis) for s in shipped.springs
    ]
    np.testing.assert_allclose(
        [s.stiffness for s in fm.springs], [s.stiffness for s in shipped.springs], rtol=1e-12
    )
    np.testing.assert_allclose(
        [s.damping for s in fm.springs], [s.damping for s in shipped.springs], rtol=1e-12
    )
    np.testing.assert_array_equal(fm.K, shipped.K)
    np.testing.assert_array_equal(fm.C, shipped.C)
    np.testing.assert_array_equal(fm.e_idx_v, shipped.e_idx_v)
    assert fm.links == shipped.links


def test_spec_file_matches_the_parameter_file():
    from_file = load_specs(URDF_DIR / "adam_arm_spec.toml")
    assert from_file == adam_arm_specs()


# -------------------------------------------------------------- parameters
SOURCE = re.compile(
    r"^(Table \d+|section \d+(\.\d+)*|Fig\. ?\d+|eqs?\. ?\d+|assumed\b)"
    r"|\((Table \d+|section \d+(\.\d+)*)\)"
)


@pytest.mark.parametrize("row", PARAMS.table(), ids=lambda r: r[0])
def test_every_parameter_has_a_source(row):
    name, value, unit, source = row
    assert isinstance(source, str) and source.strip(), name
    assert SOURCE.search(source), f"{name}: source {source!r} names neither the paper nor 'assumed'"
    if source.startswith("assumed"):
        reason = source[len("assumed") :].lstrip(" ,:")
        assert len(reason) > 10, f"{name}: an assumption must say why ({source!r})"
    assert isinstance(unit, str) and unit, name
    assert value is not None, name


def test_parameter_table_is_complete():
    names = [row[0] for row in PARAMS.table()]
    assert len(names) == len(set(names))
    for key in TABLE1:
        assert key in names


@pytest.mark.parametrize("name", sorted(TABLE1))
def test_table1_values(name):
    p = getattr(PARAMS, name)
    assert p.source.startswith("Table 1")
    np.testing.assert_allclose(p.value, TABLE1[name], rtol=1e-12)


# ------------------------------------------------- every link model from the spec
@pytest.mark.parametrize("model", LINK_MODELS)
def test_the_shipped_spec_builds_every_link_model(model, tmp_path, flexarm_command):
    """``make-flexible urdf/adam_arm.urdf --spec urdf/adam_arm_spec.toml --model M``.

    The shipped spec carries Table 1's rods (copied from the paper above), the
    flexible URDF keeps the rigid arm's total mass (each link's mass is only
    redistributed), and it is the parameter file's model of the same name.
    """
    out = tmp_path / f"{model}.urdf"
    _make_flexible_cli(flexarm_command, out, "--model", model)
    specs = load_specs(URDF_DIR / "adam_arm_spec.toml", model=model)
    assert [s.diameter for s in specs] == [TABLE1["link3_diameter"], TABLE1["link5_diameter"]]
    fm = FlexibleModel.from_urdf(out)
    rigid = pin.buildModelFromUrdf(str(URDF_DIR / "adam_arm.urdf"))
    total = sum(inertia.mass for inertia in rigid.inertias)
    # Sum of a few masses of order 1 kg: rounding of the split, a few ulp.
    assert sum(inertia.mass for inertia in fm.model.inertias) == pytest.approx(total, rel=1e-13)
    assert [s.model for s in fm.links] == [model, model]
    assert out.read_text() == adam_flexible_urdf(model=model)
