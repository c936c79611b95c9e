"""A flexible URDF from a rigid URDF and a TOML spec (``flexarm make-flexible``)."""

from __future__ import annotations

import argparse

from flexarm.cli.common import TORSION_HELP, add_model_options, add_torsion_option
from flexarm.cli.help_text import joint_keys_help, spec_keys_help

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
        "beam2, precise: the chains of docs/link-models.md), and make the joints named in its "
        "[[joint]] tables flexible (motor side, rotor, spring joint: docs/flexible-joints.md); "
        "the spring data travels inside the URDF.",
        epilog=spec_keys_help()
        + "\n\n"
        + joint_keys_help()
        + "\n\nexample: urdf/adam_arm_spec.toml",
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
        help="TOML file with one [[link]] table per link and one [[joint]] table per flexible "
        "joint (or flexarm:urdf/adam_arm_spec.toml)",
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
    from flexarm.joint_spec import load_arm_spec
    from flexarm.package_files import input_path
    from flexarm.urdf_swap import make_flexible

    check_output_file("--output", args.output)
    urdf, spec = input_path(args.urdf, "URDF"), input_path(args.spec, "--spec")
    check_not_an_input("--output", args.output, (urdf, spec))
    arm = load_arm_spec(
        spec, model=args.model, segments=args.segments, torsion=args.torsion or None
    )
    make_flexible(urdf, list(arm.links), output=args.output, joints=arm.joints)
    from flexarm.model import FlexibleModel

    # Kinematics only: a flexible joint's motor inertia may come from the servo, later.
    fm = FlexibleModel.from_urdf(args.output, kinematics_only=True)
    models = sorted({s.model for s in fm.links})
    joints = f", {len(arm.joints)} flexible joints" if arm.joints else ""
    print(
        f"wrote {args.output} ({len(arm.links)} flexible links{joints}, {fm.n_e} springs"
        + (f", model {', '.join(models)})" if models else ")")
    )
    return 0
