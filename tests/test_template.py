"""``flexarm run --template`` (flexarm.control.config.template): every value it shows is the code's.

The template says "Commented lines show optional keys with their default": each
commented ``# key = value`` line must equal the default the code applies when
the key is left out (read from the classes themselves: ``Experiment``,
``ContactParameters``, the QP law's limits, ``ArmConfig``), and each written
line must equal the shipped ADAM configuration (``examples/adam_pair.toml``),
which ``flexarm reproduce`` reproduces. Before, ``# posture_gain = 1.0`` showed
a default the code never used (10 1/s on redundant arms).
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from pathlib import Path

import pytest
import tomllib

from flexarm.contact import ContactParameters
from flexarm.control.config.schema import ArmConfig
from flexarm.control.config.template import config_template
from flexarm.control.laws.limits import default_limits
from flexarm.control.laws.posture import DEFAULT_POSTURE_GAIN
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.control.scenario.experiment import Experiment
from flexarm.joint_spec import FlexibleJointSpec

ADAM_PAIR = Path(__file__).resolve().parents[1] / "examples" / "adam_pair.toml"
#: ``# key = value  # comment`` or ``key = value  # comment`` (a value without " #").
LINE = re.compile(r"^(?P<hash>#\s*)?(?P<key>[A-Za-z_]+)\s*=\s*(?P<value>.+?)(\s+#.*)?$")
#: Commented lines that are examples of another way, not defaults (named in the template).
EXAMPLES = {
    ("arm.link", "link"),
    ("arm.link", "length"),
    ("arm.link", "EI"),
    ("object", "grasp"),
    # A flexible joint's table is an example: its joint and stiffness have no default, the
    # rotor inertia's default is the servo's (no number to write).
    ("arm.joint", "joint"),
    ("arm.joint", "stiffness"),
    ("arm.joint", "rotor_inertia"),
}


def _lines():
    """``(section, key, value, commented)`` of every key line of the template."""
    section = ""
    for raw in config_template().splitlines():
        line = raw.strip()
        head = re.match(r"^#?\s*\[\[?([a-z.]+)\]\]?", line)
        if head:
            section = head.group(1)
            continue
        m = LINE.match(line)
        if m and not line.startswith("# ---"):
            value = tomllib.loads(f"v = {m['value']}")["v"]
            yield section, m["key"], value, bool(m["hash"])


def _signature_defaults(func) -> dict:
    return {
        name: p.default
        for name, p in inspect.signature(func).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def code_defaults() -> dict:
    """``(section, key) -> default`` as the code applies it, read from its classes."""
    out = {}
    exp = Experiment()
    for f in dataclasses.fields(Experiment):
        out[("task", f.name)] = getattr(exp, f.name)
    out[("task", "posture_gain")] = DEFAULT_POSTURE_GAIN  # None: this gain on redundant arms
    out[("task", "controller")] = "hybrid"  # None: the hybrid law named by task.law
    out[("task", "joint_dynamics")] = True
    contact = ContactParameters()
    for f in dataclasses.fields(ContactParameters):
        out[("grasp", f.name)] = getattr(contact, f.name)  # None resolved (k_t = k_n, ...)
    out[("grasp", "model")] = "rigid"
    limits = _signature_defaults(default_limits)
    qp = _signature_defaults(QPHybridController.__init__)
    for key in ("position_gain", "velocity_margin", "position_margin", "effort_limits"):
        out[("qp", key)] = limits[key]
    for key in ("posture_weight", "internal_weight", "retime"):
        out[("qp", key)] = qp[key]
    for name in ("velocity_scale", "link_side_sensors"):
        out[("arm", name)] = next(
            f.default for f in dataclasses.fields(ArmConfig) if f.name == name
        )
    out[("arm", "locked")] = {}
    out[("arm.joint", "damping")] = next(
        f.default for f in dataclasses.fields(FlexibleJointSpec) if f.name == "damping"
    )
    out[("output", "layout")] = "generic"
    return out


def _same(a, b) -> bool:
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b  # exact: the template writes the code's own decimals


def test_every_commented_key_shows_the_codes_default():
    defaults = code_defaults()
    checked = 0
    for section, key, value, commented in _lines():
        if not commented or (section, key) in EXAMPLES:
            continue
        assert (section, key) in defaults, f"[{section}] {key}: no known default to compare"
        assert _same(value, defaults[(section, key)]), (section, key, value)
        checked += 1
    assert checked >= 30  # every optional key of [task], [grasp], [qp] and [arm]


def test_every_written_key_is_the_adam_configurations():
    adam = tomllib.loads(ADAM_PAIR.read_text())
    tables = {"": adam, "arm": adam["arm"][0], **{k: adam[k] for k in ("object", "task", "servo")}}
    tables["output"] = adam["output"]
    seen_arm = 0
    for section, key, value, commented in _lines():
        if commented or section in ("grasp",):
            continue  # [grasp]'s model = "rigid" is the default (checked above)
        if section == "arm" and key == "urdf":
            seen_arm += 1
        table = adam["arm"][seen_arm - 1] if section == "arm" else tables[section]
        assert _same(value, table[key]), (section, key, value, table[key])


@pytest.mark.parametrize("key", ["posture_gain"])
def test_the_posture_gain_line_says_where_the_default_applies(key):
    line = next(raw for raw in config_template().splitlines() if key in raw)
    assert f"{DEFAULT_POSTURE_GAIN:g}" in line and "redundant" in line
