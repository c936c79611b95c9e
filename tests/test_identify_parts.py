"""The pieces of ``flexarm identify``: the arm evaluated in place, the spec it writes, the CLI.

* :class:`~flexarm.identify.ArmModel` changes only stiffness and damping entries and a
  body's inertia; checked against the model rebuilt from the changed spec (and the
  payload written into the URDF, :func:`flexarm.payload.add_payload`) on every link model:
  the same matrices to rounding, the same frequencies to the eigensolver's rounding.
* The spec file reads back to the same specs bit for bit (floats written with ``repr``).
* The command writes the calibrated spec and the JSON report; bad options are one line.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from flexarm.adam.arm import adam_arm_specs, adam_rigid_urdf
from flexarm.cli import main
from flexarm.exceptions import InvalidInputError, InvalidSpecError, URDFError
from flexarm.identify import ArmModel, parse_free, spec_text
from flexarm.mechanics import locked_joint_modes, static_equilibrium
from flexarm.model import FlexibleModel
from flexarm.payload import Payload, add_payload, load_payload, parse_payload
from flexarm.spec import load_specs
from flexarm.urdf_swap import make_flexible

URDF = adam_rigid_urdf()
EPS = np.finfo(float).eps
VARIANTS = [
    dict(model="paper"),
    dict(model="beam", torsion=True),
    dict(model="beam2", torsion=True),
    dict(model="beam2c", torsion=True),
    dict(model="precise", segments=4),
]
FREE = "link3.EI,link3.GJ,link5.EI,link5.damping_ratio,payload.mass"


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: "-".join(map(str, v.values())))
def test_the_arm_evaluated_in_place_is_the_arm_rebuilt(variant):
    specs = adam_arm_specs(**variant)
    place = Payload("hand", (0.04, 0.01, -0.02), 0.0)
    arm = ArmModel(URDF, specs, (), place)
    free = parse_free(FREE if variant["model"] != "paper" else FREE.replace("link3.GJ,", ""),
                      specs, place, arm.fmodel.total_mass)  # fmt: skip
    arm.set_free(free)
    rng = np.random.default_rng(7)
    values = arm.nominal * rng.uniform(0.7, 1.4, len(free))
    values[-1] = 0.3  # the payload [kg]
    K, C = arm.matrices(values)
    from flexarm.identify import apply_parameters

    specs2, place2 = apply_parameters(specs, place, free, values)
    rebuilt = FlexibleModel.from_urdf(
        add_payload(make_flexible(URDF, specs2), place2), joint_dynamics=False
    )
    scale = np.max(np.abs(rebuilt.K_ee))
    np.testing.assert_allclose(K, rebuilt.K_ee, rtol=0, atol=16 * EPS * scale)
    np.testing.assert_allclose(C, rebuilt.C_ee, rtol=0, atol=16 * EPS * np.max(np.abs(C)))
    joints = {"joint4": 0.9, "joint6": -0.4}
    got = arm.modes(values, joints)
    q = rebuilt.neutral()
    for name, v in joints.items():
        q[rebuilt.model.joints[rebuilt.model.getJointId(name)].idx_q] = v
    ref = locked_joint_modes(rebuilt, static_equilibrium(rebuilt, q).q).frequencies
    # The statics stop at 1e-13 m and the eigensolver rounds at n eps of the largest mode.
    np.testing.assert_allclose(got.frequencies, ref, rtol=1e-9)


def test_the_spec_file_reads_back_bit_for_bit(tmp_path):
    specs = [
        dataclasses.replace(s, EI_y=s.EI_y * 0.8123456789, EI_z=s.EI_z * 0.8123456789, GJ=1.0 / 3)
        for s in adam_arm_specs(model="precise", segments=7)
    ]
    place = Payload("hand", (0.05, 0.0, 1.0 / 7), 0.1234567891234)
    path = tmp_path / "cal.toml"
    path.write_text(spec_text(specs, place, "calibrated\nsecond line"))
    assert load_specs(path) == specs
    assert load_payload(path) == place
    assert path.read_text().startswith("# calibrated\n# second line\n")


def test_a_payload_on_a_flexible_link_or_elsewhere_wrong_is_refused():
    text = make_flexible(URDF, adam_arm_specs())
    with pytest.raises(URDFError, match="flexible link"):
        add_payload(text, Payload("link3", (0.1, 0, 0), 1.0))
    with pytest.raises(URDFError, match="not a link"):
        add_payload(text, Payload("nowhere", (0.1, 0, 0), 1.0))
    with pytest.raises(InvalidSpecError) as err:
        parse_payload({"frame": "hand", "position": [0, 0], "mass": 1.0})
    assert err.value.field == "payload.position"
    with pytest.raises(InvalidInputError) as err:
        Payload("hand", (0, 0, 0), -1.0)
    assert err.value.field == "payload.mass"


def _measured_file(path, arm, names=("straight",)):
    lines = []
    for name in names:
        m = arm.modes([], {}, 4)
        lines += ["[[posture]]", f'name = "{name}"', "joints = { joint2 = 0.0 }"]
        for f, k in zip(m.frequencies[:4], m.kinds[:4], strict=True):
            lines += ["[[posture.mode]]", f"frequency = {float(f)!r}", f'character = "{k}"']
    path.write_text("\n".join(lines) + "\n")


def test_the_command_writes_the_calibrated_spec_and_its_report(tmp_path, capsys):
    specs = adam_arm_specs(model="precise", segments=4)
    true = [dataclasses.replace(specs[0], EI_y=250.0, EI_z=250.0), specs[1]]
    _measured_file(tmp_path / "m.toml", ArmModel(URDF, true))
    (tmp_path / "arm.urdf").write_text(URDF)
    status = main([
        "identify", str(tmp_path / "arm.urdf"), "--spec", "flexarm:urdf/adam_arm_spec.toml",
        "--measured", str(tmp_path / "m.toml"), "--free", "link3.EI", "--segments", "4",
        "-o", str(tmp_path / "cal.toml"), "--json", str(tmp_path / "r.json"),
    ])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0 and "link3.EI" in out and "unidentifiable" not in out
    cal = load_specs(tmp_path / "cal.toml")
    assert abs(cal[0].EI_y / 250.0 - 1) < 1e-6  # the same model made the data
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["parameters"][0]["name"] == "link3.EI" and len(report["modes"]) == 4


def test_the_command_names_a_bad_option(tmp_path, capsys):
    status = main([
        "identify", "flexarm:urdf/adam_arm.urdf", "--spec", "flexarm:urdf/adam_arm_spec.toml",
        "--measured", "m.toml", "--free", "link3.EI", "--payload", "hand:0.1,0",
        "-o", str(tmp_path / "cal.toml"),
    ])  # fmt: skip
    err = capsys.readouterr().err
    assert status == 2 and "--payload" in err and err.count("\n") == 1
