"""A configuration's [qp] table (flexarm.control.config.qp_table): the QP law's options from a file."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import tomllib

from flexarm.control.config.loader import parse_config
from flexarm.control.config.pair import config_controller, run_pair
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.exceptions import InvalidInputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def limits_data():
    return tomllib.loads((EXAMPLES / "panda_limits.toml").read_text())


def _with_qp(data, qp, controller="qp"):
    out = copy.deepcopy(data)
    out["qp"] = qp
    if controller is None:
        out["task"].pop("controller", None)
    else:
        out["task"]["controller"] = controller
    return out


def test_the_options_reach_the_law(limits_data, monkeypatch):
    seen = {}
    original = QPHybridController.__init__

    def spy(self, *args, **kwargs):
        original(self, *args, **kwargs)
        seen.update(position_gain=self.position_gain, velocity_margin=self.velocity_margin)

    monkeypatch.setattr(QPHybridController, "__init__", spy)
    data = _with_qp(limits_data, {"position_gain": 0.02, "velocity_margin": 0.2})
    cfg = parse_config(data, EXAMPLES)
    assert cfg.qp_options == {"position_gain": 0.02, "velocity_margin": 0.2}
    out = run_pair(cfg, duration=0.05)
    assert seen == {"position_gain": 0.02, "velocity_margin": 0.2}
    assert out.result.law == "qp" and "active_bounds" in out.result.law_log


def test_without_a_qp_table_nothing_changes(limits_data):
    data = copy.deepcopy(limits_data)
    del data["qp"]
    cfg = parse_config(data, EXAMPLES)
    assert cfg.qp_options is None and config_controller(cfg) == "qp"


@pytest.mark.parametrize(
    ("qp", "controller", "field"),
    [
        ({"position_gian": 0.02}, "qp", "qp.position_gian"),
        ({"position_gain": "gentle"}, "qp", "qp.position_gain"),
        ({"effort_limits": 1}, "qp", "qp.effort_limits"),
        ({"position_gain": True}, "qp", "qp.position_gain"),
        ({"position_gain": 0.02}, None, "qp"),
        ({"position_gain": 0.02}, "hybrid", "qp"),
        ("fast", "qp", "qp"),
    ],
)
def test_a_bad_table_is_named_when_the_file_is_read(limits_data, qp, controller, field):
    with pytest.raises(InvalidInputError) as err:
        parse_config(_with_qp(limits_data, qp, controller), EXAMPLES)
    assert err.value.field == field


@pytest.mark.parametrize(
    ("key", "value"), [("position_gain", 2.0), ("velocity_margin", 1.0), ("posture_weight", -1.0)]
)
def test_a_value_the_law_refuses_is_named_as_written(limits_data, key, value):
    cfg = parse_config(_with_qp(limits_data, {key: value}), EXAMPLES)
    with pytest.raises(InvalidInputError) as err:
        run_pair(cfg, duration=0.05)
    assert err.value.field == f"qp.{key}"


def test_the_limit_keys_become_the_laws_limits():
    from flexarm.control.config.qp_table import qp_law_options
    from flexarm.control.laws.limits import EffortLimit, PositionLimit, VelocityLimit

    opts = qp_law_options({"position_gain": 0.02, "effort_limits": True, "retime": True})
    assert set(opts) == {"limits", "retime"}
    kinds = [type(limit) for limit in opts["limits"]]
    assert kinds == [VelocityLimit, PositionLimit, EffortLimit]
    assert opts["limits"][1].gain == 0.02 and opts["limits"][0].margin == 0.15
    assert [type(x) for x in qp_law_options({})["limits"]] == [VelocityLimit, PositionLimit]
    with pytest.raises(InvalidInputError) as err:
        qp_law_options({"limits": [], "position_gain": 0.02})
    assert err.value.field == "limits"
