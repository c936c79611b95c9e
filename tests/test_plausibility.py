"""Physical plausibility where a model is built: each bound with its reason in the message.

Issue 30's accepted nonsense (exit 0): ``damping_ratio = 1e9``, gravity 1e9
m/s^2 (212 km deflections, one warning), ``motion_duration = 1e9``, ``--mu
1e9``, a 1e6 kg object and a base 1e9 m away ("closed-chain statics did not
converge in 50 iterations"). The URDF's own bounds (masses, inertias, limits)
are in tests/test_urdf_check.py.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexarm.cli import main
from flexarm.contact import ContactParameters
from flexarm.contact.patch import MAX_FRICTION_COEFFICIENT
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.experiment_checks import MAX_MOTION_TO_RUN
from flexarm.exceptions import InvalidInputError, InvalidSpecError
from flexarm.input_checks import MAX_GRAVITY, check_gravity
from flexarm.spec import MAX_DAMPING_RATIO, FlexibleLinkSpec

REPO = Path(__file__).resolve().parents[1]
ADAM_PAIR = REPO / "examples" / "adam_pair.toml"
SETTINGS = settings(max_examples=40)  # the rest: conftest's profile


def _run_config(tmp_path, capsys, old: str, new: str) -> str:
    text = ADAM_PAIR.read_text()
    assert old in text
    cfg = tmp_path / "pair.toml"
    cfg.write_text(text.replace(old, new, 1))
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e9]", ["task.gravity", "10 g"]),
        ("motion_duration = 3.0 ", "motion_duration = 1e9 ", ["task.motion_duration", "1000"]),
        ("mass = 0.5 ", "mass = 1e6 ", ["object.mass", "times the arms' own mass"]),
        (
            "base = { xyz = [0.0, -0.35, 0.0] }",
            "base = { xyz = [0.0, -1e9, 0.0] }",
            ["arm[1].base", "apart"],
        ),
    ],
    ids=["gravity", "motion_duration", "object_mass", "base"],
)
def test_nonsense_in_a_configuration_is_named_with_its_reason(tmp_path, capsys, old, new, needles):
    err = _run_config(tmp_path, capsys, old, new)
    for needle in needles:
        assert needle in err, err


def test_a_friction_coefficient_of_1e9_is_refused(tmp_path, capsys):
    assert main(["reproduce", "--grasp", "compliant", "--mu", "1e9", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "friction_coefficient: got 1000000000.0" in err and "below about 2" in err


def test_a_damping_ratio_of_1e9_is_refused():
    with pytest.raises(InvalidSpecError) as err:
        FlexibleLinkSpec("l", 0.3, 100.0, damping_ratio=1e9)
    assert err.value.field == "damping_ratio" and "critical" in str(err.value)


def test_a_million_kg_box_in_the_adam_pair_is_named():
    from flexarm.adam.system import adam_system

    p = __import__("flexarm.adam.params", fromlist=["PARAMS"]).PARAMS
    heavy = dataclasses.replace(p, object_mass=dataclasses.replace(p.object_mass, value=1e6))
    with pytest.raises(InvalidInputError) as err:
        adam_system(heavy)
    assert err.value.field == "object.mass"


@SETTINGS
@given(g=st.tuples(*[st.floats(-1e10, 1e10, allow_nan=False)] * 3))
def test_gravity_property(g):
    """Accepted iff |g| <= MAX_GRAVITY (10 g), the norm computed here."""
    norm = math.sqrt(sum(x * x for x in g))
    try:
        out = check_gravity("gravity", g)
    except InvalidInputError as exc:
        assert norm > MAX_GRAVITY and "10 g" in str(exc)
        return
    assert norm <= MAX_GRAVITY * (1 + 1e-12)
    np.testing.assert_array_equal(out, g)


@SETTINGS
@given(
    zeta=st.floats(0.0, 1e12),
    mu=st.floats(0.0, 1e12),
    motion=st.floats(1e-3, 1e12),
    duration=st.floats(0.015, 1e6),
)
def test_plausibility_property(zeta, mu, motion, duration):
    """Each bound accepts exactly its range (the bounds are the module constants)."""
    try:
        FlexibleLinkSpec("l", 0.3, 100.0, damping_ratio=zeta)
        assert zeta <= MAX_DAMPING_RATIO
    except InvalidSpecError:
        assert zeta > MAX_DAMPING_RATIO
    try:
        ContactParameters(friction_coefficient=mu)
        assert mu <= MAX_FRICTION_COEFFICIENT
    except InvalidInputError:
        assert mu > MAX_FRICTION_COEFFICIENT
    try:
        Experiment(motion_duration=motion, duration=duration)
        assert motion <= MAX_MOTION_TO_RUN * duration
    except InvalidInputError as exc:
        assert exc.field == "motion_duration" and motion > MAX_MOTION_TO_RUN * duration
