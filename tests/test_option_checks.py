"""The QP law's options and limits that hung a run or made it nonsense (control/laws/option_checks).

Issue 30: the QP law with ``position_margin = 10`` or with lower and upper
limits swapped hung (or drove the joints out of their limits at full rate),
``QPHybridController(position_gain="0.1")`` was a traceback, and a NaN angle
gave NaN bounds. Each is refused where it enters, naming it.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest

from flexarm.control.laws.interface import JointLimits
from flexarm.control.laws.limits import PositionLimit, default_limits
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.servo import VelocityServo
from flexarm.exceptions import InvalidInputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def pair():
    from flexarm.control.config.pair import build_pair

    return build_pair(EXAMPLES / "panda_limits.toml")


@pytest.fixture(scope="module")
def adam():
    from flexarm.adam.system import adam_system

    return adam_system()


def test_a_margin_that_empties_a_joints_range_is_refused_at_once(pair):
    limits = JointLimits.from_system(pair.system)
    span = limits.upper - limits.lower
    narrow = float(np.min(span[np.isfinite(span)]))
    start = time.perf_counter()
    with pytest.raises(InvalidInputError) as err:
        QPHybridController.from_experiment(
            pair.system, pair.servo.gain, pair.config.experiment, "integral",
            limits=[PositionLimit(margin=10.0)],
        )  # fmt: skip
    assert time.perf_counter() - start < 30.0
    assert err.value.field == "position_margin" and f"{0.5 * narrow:.4g}" in str(err.value)
    # Half the narrowest range, less a hair, is still a range: accepted.
    QPHybridController.from_experiment(
        pair.system, pair.servo.gain, pair.config.experiment, "integral",
        limits=[PositionLimit(margin=0.499 * narrow)],
    )  # fmt: skip


def test_the_configurations_qp_margin_is_named_as_written(tmp_path, capsys):
    from flexarm.cli import main

    text = (EXAMPLES / "panda_limits.toml").read_text()
    cfg = tmp_path / "m.toml"
    cfg.write_text(
        text.replace("position_gain = 0.02", "position_gain = 0.02\nposition_margin = 10.0", 1)
    )
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "position_margin: got 10.0" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("field", "change"),
    [
        ("limits.lower", lambda lim: dict(lower=lim.upper + 1.0)),
        ("limits.velocity", lambda lim: dict(velocity=-np.abs(lim.velocity))),
        ("limits.effort", lambda lim: dict(effort=-np.ones_like(lim.effort))),
        ("limits.lower", lambda lim: dict(lower=np.full_like(lim.lower, np.nan))),
    ],
    ids=["swapped", "negative-velocity", "negative-effort", "nan"],
)
def test_joint_limits_out_of_order_negative_or_nan_are_refused(adam, field, change):
    lim = JointLimits.from_system(adam)
    with pytest.raises(InvalidInputError) as err:
        dataclasses.replace(lim, **change(lim))
    assert err.value.field == field


@pytest.mark.parametrize("key", ["position_gain", "position_margin", "velocity_margin"])
def test_a_limit_option_given_to_the_law_says_where_it_belongs(adam, key):
    exp = Experiment()
    with pytest.raises(InvalidInputError) as err:
        QPHybridController.from_experiment(adam, VelocityServo.adam().gain, exp, **{key: "0.1"})
    assert err.value.field == key and "default_limits" in str(err.value)
    with pytest.raises(InvalidInputError) as err:
        default_limits(**{key: "0.1"})
    assert err.value.field == key


def test_a_nan_angle_is_refused_before_the_bounds(adam):
    ctrl = QPHybridController.from_experiment(adam, VelocityServo.adam().gain, Experiment())

    class Sample:
        theta = np.full(ctrl.servo_gain.size, np.nan)
        theta_dot = np.zeros(ctrl.servo_gain.size)

    with pytest.raises(InvalidInputError) as err:
        ctrl.box(Sample())
    assert err.value.field == "theta"
