"""The command line's help texts and ``flexarm info`` (flexarm.cli.main, flexarm.cli.help_text).

Help reads as help: no Sphinx roles, double backticks or LaTeX backslashes in
any ``--help``, and every option that takes a value states its default.
"""

from __future__ import annotations

import argparse
import re

import pytest

from flexarm.cli.help_text import plain_text
from flexarm.cli.main import build_parser, main
from flexarm.spec import LINK_MODELS

MARKUP = re.compile(r"``|:[a-z]+:`|\\[a-zA-Z]")


def _subparsers():
    parser = build_parser()
    (action,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_help_has_no_markup_and_every_option_a_default(name):
    sub = _subparsers()[name]
    text = sub.format_help()
    assert not MARKUP.search(text), MARKUP.search(text).group(0)
    for action in sub._actions:
        if action.option_strings and action.nargs != 0 and not action.required:
            assert "default" in (action.help or ""), (name, action.dest)


def test_plain_text_strips_roles_and_latex():
    assert plain_text(":math:`c = 2\\zeta\\sqrt{k m}` [N s/m]") == "c = 2 zeta sqrt(k m) [N s/m]"
    assert plain_text("one of :data:`LINK_MODELS`, ``None``") == (
        f"one of {', '.join(LINK_MODELS)}, None"
    )


def test_info_labels_every_number(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    for line in out.splitlines()[1:]:
        numbers = re.findall(r"-?\d+\.\d+", line)
        units = re.findall(r"\d (mm|Hz|N/m|N s/m|N m/rad|N m s/rad)\b", line)
        assert len(numbers) == len(units), line


def test_run_template_prints_a_configuration(capsys):
    from flexarm.control.config.template import config_template

    assert main(["run", "--template"]) == 0
    assert capsys.readouterr().out == config_template()


def test_run_without_config_names_what_is_missing(capsys):
    assert main(["run"]) == 2
    assert "CONFIG" in capsys.readouterr().err


def test_make_flexible_takes_flexarm_paths(tmp_path, capsys):
    """``flexarm:`` names the installed files for make-flexible too, as for ``run``."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    a, b = tmp_path / "a.urdf", tmp_path / "b.urdf"
    args = ["--spec", "flexarm:urdf/adam_arm_spec.toml", "-o", str(a)]
    assert main(["make-flexible", "flexarm:urdf/adam_arm.urdf", *args]) == 0
    plain = [
        str(repo / "urdf" / "adam_arm.urdf"),
        "--spec",
        str(repo / "urdf" / "adam_arm_spec.toml"),
    ]
    assert main(["make-flexible", *plain, "-o", str(b)]) == 0
    assert a.read_text() == b.read_text()
    assert main(["make-flexible", "flexarm:nowhere/x.urdf", *args]) == 2
    assert "URDF" in capsys.readouterr().err


def _info(capsys, *args) -> list[str]:
    assert main(["info", *args]) == 0
    return capsys.readouterr().out.splitlines()


def test_info_of_adam_by_urdf_and_spec_is_the_defaults(capsys):
    """Two code paths to ADAM's arm: the default's lines below its title are the same."""
    from flexarm.adam import PARAMS

    posture = ",".join(
        f"{n}={v!r}"
        for n, v in zip(PARAMS.value("joint_names"), PARAMS.value("posture_arm1"), strict=True)
    )
    for model in ("paper", "beam2"):
        default = _info(capsys, "--model", model)
        named = _info(
            capsys,
            "flexarm:urdf/adam_arm.urdf",
            "--spec",
            "flexarm:urdf/adam_arm_spec.toml",
            "--posture",
            posture,
            "--model",
            model,
        )
        assert default[0].startswith("ADAM arm") and named[0].startswith("adam_arm.urdf")
        assert named[1].startswith("  posture: joint2 ")
        assert default[1:] == named[2:]


def test_info_on_the_shipped_pairs_and_spec(capsys):
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    for pair in ("ur5_pair.toml", "panda_pair.toml"):
        out = _info(capsys, str(repo / "examples" / pair))
        titles = [line for line in out if line.startswith("arm ")]
        assert [t.split(" (")[0] for t in titles] == [f"arm 1 of {pair}", f"arm 2 of {pair}"]
        assert sum("locked-joint natural frequencies" in line for line in out) == 2
        for line in out:  # every number with its unit, as the default's
            if line.startswith("  ") and "grasp:" not in line:
                numbers = re.findall(r"-?\d+\.\d+", line)
                units = re.findall(r"\d (mm|Hz|N/m|N s/m|N m/rad|N m s/rad)\b", line)
                assert len(numbers) == len(units), line
    out = _info(
        capsys,
        "example-robot-data:ur_description/urdf/ur5_robot.urdf",
        "--spec",
        "flexarm:urdf/ur5_spec.toml",
        "--model",
        "beam2",
    )
    assert out[0] == "ur5_robot.urdf (links upper_arm_link, forearm_link flexible, beam2 model)"


def test_shipped_ur5_spec_is_the_ur5_pairs_links_with_rods():
    """urdf/ur5_spec.toml: the links of examples/ur5_pair.toml, plus steel rods of their EI."""
    import dataclasses
    import math
    from pathlib import Path

    from flexarm.control.config import load_config
    from flexarm.spec import STEEL_YOUNGS_MODULUS, load_specs

    repo = Path(__file__).resolve().parents[1]
    shipped = load_specs(repo / "urdf" / "ur5_spec.toml")
    pair = load_config(repo / "examples" / "ur5_pair.toml")
    for arm in pair.arms:
        bare = [dataclasses.replace(s, diameter=None, density=None) for s in shipped]
        assert tuple(bare) == arm.links
    for s in shipped:  # a steel rod's EI within 25 % of the spec's (its diameter's rounding)
        ei = STEEL_YOUNGS_MODULUS * math.pi * s.diameter**4 / 64
        assert 0.75 < ei / math.sqrt(s.EI_y * s.EI_z) < 1.25
