"""The paper's section-6 experiment on ADAM, both force laws (``flexarm reproduce``)."""

from __future__ import annotations

import argparse

from flexarm.cli.common import TORSION_HELP, add_model_options, add_torsion_option, report_runs

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "reproduce"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``reproduce`` subcommand's options."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's section-6 experiment on ADAM (paper and integral laws)",
    )
    p.add_argument("--out", default="results", help="output folder (default: %(default)s)")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (the summary and the written files are still printed)",
    )
    p.add_argument(
        "--joints",
        action="store_true",
        help="add joint angle, velocity and command columns to the CSV files and write "
        "joints.png (the default columns are unchanged)",
    )
    add_model_options(p, "paper")
    _add_plant_options(p)
    _add_task_options(p)
    add_torsion_option(p, TORSION_HELP)
    return p


def _add_plant_options(p) -> None:
    """``--plant``, ``--grasp`` and the compliant grasp's contact options."""
    p.add_argument(
        "--plant",
        choices=("nonlinear", "linear"),
        default="nonlinear",
        help="nonlinear: the closed-chain dynamics; linear: the ZOH model of eq. 34 "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--grasp",
        choices=("rigid", "compliant"),
        default="rigid",
        help="rigid: the hands welded to the box; compliant: the box a free body held by "
        "friction (contact stiffness, Coulomb friction; adds the slip, F_n, stick and held "
        "columns) (default: %(default)s)",
    )
    p.add_argument(
        "--mu",
        type=float,
        default=None,
        help="Coulomb friction coefficient [-] of the compliant grasp (default: 0.2)",
    )
    p.add_argument(
        "--contact-stiffness",
        type=float,
        default=None,
        help="contact stiffness of the compliant grasp, normal and tangential [N/m] (default: 1e4)",
    )


def _add_task_options(p) -> None:
    """The task's internal force and moment, and the object's mass."""
    p.add_argument(
        "--internal-force",
        type=float,
        default=None,
        help="desired internal squeeze force F_rx [N] (default: 10)",
    )
    p.add_argument(
        "--internal-moment",
        type=float,
        default=None,
        help="desired internal moment N_rz [N m] (default: 0.5)",
    )
    p.add_argument(
        "--object-mass",
        type=float,
        default=None,
        help="mass of the held box [kg] (default: 0.5)",
    )


def handle(args) -> int:
    from flexarm.control.config.reproduce import reproduce
    from flexarm.input_checks import check_output_dir

    contact = None
    if args.grasp == "compliant":
        from flexarm.contact import ContactParameters

        given = {}
        if args.mu is not None:
            given["friction_coefficient"] = args.mu
        if args.contact_stiffness is not None:
            given["normal_stiffness"] = args.contact_stiffness
        contact = ContactParameters(**given)
    elif args.mu is not None or args.contact_stiffness is not None:
        from flexarm.exceptions import InvalidInputError

        raise InvalidInputError("--grasp", args.grasp, "'compliant' with --mu/--contact-stiffness")
    if args.object_mass is not None:
        from flexarm.input_checks import check_positive

        check_positive("--object-mass", args.object_mass)
    done = reproduce(
        out_dir=check_output_dir("--out", args.out),
        progress=not args.quiet,
        model=args.model,
        segments=args.segments,
        plant=args.plant,
        joints=args.joints,
        grasp=args.grasp,
        contact=contact,
        internal_force=args.internal_force,
        internal_moment=args.internal_moment,
        object_mass=args.object_mass,
        torsion=args.torsion,
    )
    return report_runs(done.summaries.values(), done.files.values())
