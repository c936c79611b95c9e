"""A flexible URDF from a rigid URDF and a TOML spec (``flexarm make-flexible``)."""

from __future__ import annotations

import argparse

from flexarm.cli.common import TORSION_HELP, add_model_options, add_torsion_option
from flexarm.cli.help_text import spec_keys_help

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "make-flexible"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``make-flexible`` subcommand's options."""
    p = sub.add_parser(
        "make-flexible",
        help="write a flexible URDF from a rigid URDF and a TOML spec",
        description="Split the links named in SPEC at the tip of their elastic part and insert "
        "the link model's passive spring joints there (paper: two prismatic springs; beam, "
        "beam2, precise: the chains of docs/link-models.md); the spring data travels inside "
        "the URDF.",
        epilog=spec_keys_help() + "\n\nexample: urdf/adam_arm_spec.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "urdf",
        help="rigid-arm URDF: a path, flexarm:urdf/adam_arm.urdf or "
        "example-robot-data:<path> (as in a configuration file), e.g. "
        "example-robot-data:ur_description/urdf/ur5_robot.urdf",
    )
    p.add_argument(
        "--spec",
        required=True,
        help="TOML file with one [[link]] table per link (or flexarm:urdf/adam_arm_spec.toml)",
    )
    p.add_argument(
        "-o", "--output", required=True, help="flexible URDF to write (not the input URDF)"
    )
    add_model_options(p, None)
    add_torsion_option(p, TORSION_HELP + " (overrides the spec file's; default: off)")
    return p


def handle(args) -> int:
    from flexarm.input_checks import check_output_file
    from flexarm.input_files import check_not_an_input
    from flexarm.package_files import input_path
    from flexarm.spec import load_specs
    from flexarm.urdf_swap import make_flexible

    check_output_file("--output", args.output)
    urdf, spec = input_path(args.urdf, "URDF"), input_path(args.spec, "--spec")
    check_not_an_input("--output", args.output, (urdf, spec))
    specs = load_specs(spec, model=args.model, segments=args.segments, torsion=args.torsion or None)
    make_flexible(urdf, specs, output=args.output)
    from flexarm.model import FlexibleModel

    fm = FlexibleModel.from_urdf(args.output)
    models = sorted({s.model for s in fm.links})
    print(
        f"wrote {args.output} ({len(specs)} flexible links, {fm.n_e} springs, "
        f"model {', '.join(models)})"
    )
    return 0
