"""``flexarm identify``: an arm's links and payload calibrated to measured locked-joint modes.

The measurements are synthetic: flexarm's own ``precise`` model with 20
segments of the ADAM arm whose rods' EI and GJ differ from the spec by -20 %
to +25 % and with an unknown payload at the hand; the calibration fits the
``precise`` model with 10 segments. The tolerances come from what separates
the two: the 10-segment model's discretisation error (about 0.2 % on these
modes, flexarm.identify.accuracy), which a frequency ~ sqrt(EI) turns into
about twice that on a stiffness.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm.adam.arm import adam_arm_specs, adam_rigid_urdf
from flexarm.exceptions import FlexarmWarning, InvalidInputError
from flexarm.identify import (
    ArmModel,
    MeasuredMode,
    MeasuredModes,
    MeasuredPosture,
    identify,
    parse_measured,
)
from flexarm.payload import Payload

URDF = adam_rigid_urdf()
POSTURES = {
    "straight": {},
    "bent": {"joint4": 1.0, "joint6": -0.6},
    "third": {"joint2": 0.4, "joint4": -1.3, "joint6": 0.9},
}
FREE = "link3.EI,link3.GJ,link5.EI,link5.GJ,payload.mass"
#: The changes of the true arm: (EI, GJ) factors of links 3 and 5, payload mass [kg].
FACTORS = ((0.8, 1.25), (1.15, 0.85))
PAYLOAD_MASS = 0.25
PLACE = Payload("hand", (0.05, 0.0, 0.0), 0.0)


def _true_specs():
    out = []
    for s, (fe, fg) in zip(adam_arm_specs(model="precise", segments=20), FACTORS, strict=True):
        out.append(
            dataclasses.replace(
                s, EI_y=s.EI_y * fe, EI_z=s.EI_z * fe, GJ=s.torsional_stiffness * fg
            )
        )
    return out


@pytest.fixture(scope="module")
def truth():
    specs = _true_specs()
    values = [specs[0].EI_y, specs[0].GJ, specs[1].EI_y, specs[1].GJ, PAYLOAD_MASS]
    arm = ArmModel(URDF, specs, (), dataclasses.replace(PLACE, mass=PAYLOAD_MASS))
    modes = {name: arm.modes([], joints, 10) for name, joints in POSTURES.items()}
    return np.array(values), modes


def _measured(modes, n=6, names=("straight", "bent"), noise=None, characters=True):
    posts = []
    for name in names:
        m = modes[name]
        f = m.frequencies[:n] * (1.0 if noise is None else 1.0 + noise[name])
        rows = tuple(
            MeasuredMode(float(fi), None, k if characters else None)
            for fi, k in zip(f, m.kinds[:n], strict=True)
        )
        posts.append(MeasuredPosture(name, POSTURES[name], rows))
    return MeasuredModes(tuple(posts))


@pytest.fixture(scope="module")
def calibrated(truth):
    _, modes = truth
    specs = adam_arm_specs(model="precise", segments=10)
    return identify(URDF, specs, _measured(modes), FREE, payload=PLACE, segments=10)


def test_every_changed_parameter_within_one_percent(truth, calibrated):
    values, _ = truth
    got = np.array([p.value for p in calibrated.parameters])
    assert all(p.fitted for p in calibrated.parameters) and calibrated.converged
    np.testing.assert_allclose(got, values, rtol=0.01)
    nominal = np.array([p.nominal for p in calibrated.parameters])
    assert np.all(np.abs(nominal[:4] / values[:4] - 1) > 0.1)  # the test can fail


def test_a_posture_not_measured_is_predicted_within_half_a_percent(truth, calibrated):
    _, modes = truth
    ref = modes["third"]
    cal = ArmModel(URDF, list(calibrated.specs), (), calibrated.payload).modes(
        [], POSTURES["third"], 4
    )
    nom = ArmModel(URDF, adam_arm_specs(model="precise", segments=10), (), PLACE).modes(
        [], POSTURES["third"], 4
    )
    assert cal.kinds == ref.kinds[:4]
    np.testing.assert_allclose(cal.frequencies, ref.frequencies[:4], rtol=0.005)
    nominal_error = np.abs(nom.frequencies / ref.frequencies[:4] - 1)
    assert nominal_error.max() > 0.05  # the nominal model is far off there


def test_the_report_lists_every_mode_against_both_models(calibrated):
    assert len(calibrated.modes) == 12
    for row in calibrated.modes:
        assert abs(row.calibrated / row.measured - 1) < 0.005
        assert row.paired_by == "character" and row.used
    assert max(abs(r.nominal / r.measured - 1) for r in calibrated.modes) > 0.1


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_with_one_percent_noise_the_truth_is_within_three_standard_errors(truth, seed):
    values, modes = truth
    rng = np.random.default_rng(seed)
    noise = {name: 0.01 * rng.standard_normal(6) for name in ("straight", "bent")}
    specs = adam_arm_specs(model="precise", segments=10)
    result = identify(
        URDF, specs, _measured(modes, noise=noise), FREE, payload=PLACE, segments=10,
        frequency_noise=0.01,
    )  # fmt: skip
    got = np.array([p.value for p in result.parameters])
    err = np.array([p.std_error for p in result.parameters])
    fitted = np.array([p.fitted for p in result.parameters])
    assert np.all(err[fitted] > 0)
    assert np.all(np.abs(got - values)[fitted] <= 3 * err[fitted])


def test_a_parameter_the_data_cannot_see_is_left_nominal(truth):
    """Only in-plane modes of the straight arm: twist has no share in them, GJ is unseen."""
    _, modes = truth
    m = modes["straight"]
    rows = tuple(
        MeasuredMode(float(f), None, k)
        for f, k in zip(m.frequencies, m.kinds, strict=True)
        if k == "in-plane"
    )[:3]
    measured = MeasuredModes((MeasuredPosture("straight", {}, rows),))
    specs = adam_arm_specs(model="precise", segments=10)
    result = identify(URDF, specs, measured, "link3.EI,link3.GJ", segments=10)
    by = {p.name: p for p in result.parameters}
    assert by["link3.EI"].fitted and not by["link3.GJ"].fitted
    assert by["link3.GJ"].value == by["link3.GJ"].nominal
    assert any("link3.GJ" in c for c in result.unseen)
    assert any("unidentifiable" in w for w in result.warnings)


def test_equal_pairs_pair_by_character_in_either_order(truth, calibrated):
    """The straight arm's in-plane / out-of-plane pairs: listing them the other way round
    changes nothing (the pairing follows the character, the pair's basis is aligned)."""
    _, modes = truth
    measured = _measured(modes)
    post = measured.postures[0]
    swapped = list(post.modes)
    swapped[0], swapped[1] = swapped[1], swapped[0]
    flipped = MeasuredModes(
        (dataclasses.replace(post, modes=tuple(swapped)), *measured.postures[1:])
    )
    specs = adam_arm_specs(model="precise", segments=10)
    result = identify(URDF, specs, flipped, FREE, payload=PLACE, segments=10)
    # The same optimum; the solver's path (the residuals' order) moves it only within its
    # stopping tolerances, far inside the parameters' standard errors.
    pairs = zip(result.parameters, calibrated.parameters, strict=True)
    diff = np.abs([a.value - b.value for a, b in pairs])
    assert np.all(diff <= 1e-3 * np.array([p.std_error for p in calibrated.parameters]))


def test_a_mode_beyond_a_lumped_model_is_dropped_with_a_warning():
    """beam2 puts the second bending pair 8.5 % off: fitted to it, EI would move by twice
    that; the pair is dropped (and said so), and EI stays where the first pair puts it,
    within what beam2's first modes are accurate to (0.3 % in-plane, 1.2 % out-of-plane in
    frequency, twice that in EI)."""
    nominal = adam_arm_specs(model="precise", segments=20)
    true = [dataclasses.replace(nominal[0], EI_y=230.0, EI_z=230.0), nominal[1]]
    m = ArmModel(URDF, true).modes([], {}, 6)
    rows = tuple(
        MeasuredMode(float(f), None, k) for f, k in zip(m.frequencies[:4], m.kinds[:4], strict=True)
    )
    measured = MeasuredModes((MeasuredPosture("straight", {}, rows),))
    specs = adam_arm_specs(model="beam2", torsion=True)
    with pytest.warns(FlexarmWarning, match="beyond the 'beam2' model's accuracy"):
        result = identify(URDF, specs, measured, "link3.EI", model="beam2", torsion=True)
    dropped = [r for r in result.modes if not r.used]
    assert len(dropped) == 2 and all(r.order == 2 for r in dropped)
    assert abs(result.parameters[0].value / 230.0 - 1) < 0.03


def test_bad_measurements_get_one_clear_error_each(truth):
    _, modes = truth
    specs = adam_arm_specs(model="precise", segments=5)
    measured = _measured(modes, n=3, names=("straight",))
    with pytest.raises(InvalidInputError, match="free") as err:
        identify(URDF, specs, measured, "link3.EE", segments=5)
    assert "link3.EI" in str(err.value)
    with pytest.raises(InvalidInputError) as err:
        parse_measured({"posture": [{"mode": [{"frequency": -3.0}]}]})
    assert err.value.field == "posture[0].mode[0].frequency"
    wrong = MeasuredModes((MeasuredPosture("x", {"joint9": 0.1}, measured.postures[0].modes),))
    with pytest.raises(InvalidInputError) as err:
        identify(URDF, specs, wrong, "link3.EI", segments=5)
    assert err.value.field == "posture[0].joints.joint9"
    twist = MeasuredModes((MeasuredPosture("s", {}, (MeasuredMode(5.0, None, "joint"),)),))
    with pytest.raises(InvalidInputError, match="character"):
        identify(URDF, specs, twist, "link3.EI", segments=5)
    one = _measured(modes, n=1, names=("straight",))
    with pytest.raises(InvalidInputError, match="at least as many measurements"):
        identify(URDF, specs, one, "link3.EI,link5.EI", segments=5)
