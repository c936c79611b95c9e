"""The link models against beam theory and ``precise``, and a verdict (``flexarm validate``)."""

from __future__ import annotations

import argparse

from flexarm.cli.common import add_arms_arguments, add_torsion_option, named_arms

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "validate"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``validate`` subcommand's options."""
    p = sub.add_parser(
        "validate",
        help="compare the link models (paper, beam, beam2, beam2c, with and without torsion, "
        "precise) with beam theory and precise on an arm, and say which to use",
        description="On one ADAM arm (no argument), the arm of a URDF and its spec "
        "(URDF --spec SPEC [--posture ...]) or the arms of a pair configuration (CONFIG.toml, "
        "at the posture in which they hold the object): each flexible link clamped alone "
        "against the Euler-Bernoulli closed forms, the arm's first locked-joint modes in "
        "every link model against the precise model with 20 segments (paired by character), "
        "each model's cost (nv, forward-dynamics time), and a verdict per model: the "
        "smallest model within the tolerance of precise on those modes is the one to use. "
        "Prints each step as it runs (stderr), one table per section and the verdict; writes "
        "validate.csv and validate.png. Models the spec cannot build (beam models and "
        "precise need a rod: diameter, or mass_per_length) are left out and named. "
        "Exit status 0, 2 on an input error.",
    )
    add_arms_arguments(p)
    p.add_argument("--out", default="validation", help="output folder (default: %(default)s)")
    p.add_argument(
        "--tolerance",
        type=float,
        default=2.0,
        help="the verdict's bound on a model's worst frequency error against precise [%%] "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--experiment",
        action="store_true",
        help="also run the section-6 experiment on the ADAM pair with every model (about a "
        "minute and 1.3 GB; default: off)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="run the experiment for 1.5 s instead of 6 s (implies --experiment; default: off)",
    )
    add_torsion_option(
        p,
        "compare only the models with a twist coordinate (beam, beam2 and beam2c with "
        "torsion, precise) (default: off, every model with and without torsion)",
    )
    return p


def handle(args) -> int:
    from flexarm.control.link_accuracy.report import DEFAULT_SECTIONS, validate
    from flexarm.control.scenario.run import Experiment
    from flexarm.exceptions import InvalidInputError
    from flexarm.input_checks import check_output_dir, check_positive

    tolerance = check_positive("--tolerance", args.tolerance, high=100.0) / 100.0
    out_dir = check_output_dir("--out", args.out)
    named = named_arms(args)
    run_experiment = args.experiment or args.quick
    if run_experiment and named.kind != "adam":
        raise InvalidInputError(
            "--experiment", named.label, "no arms argument (the section-6 experiment is ADAM's)"
        )
    if named.kind == "adam":
        arm = None
    elif named.kind == "arm":
        arm = named.arm
    else:
        from flexarm.control.config.arms import pair_arms

        arm = pair_arms(named)
    validate(
        out_dir=out_dir,
        experiment=Experiment(duration=1.5) if args.quick else None,
        sections=DEFAULT_SECTIONS + (("experiment",) if run_experiment else ()),
        torsion_only=args.torsion,
        arm=arm,
        tolerance=tolerance,
    )
    return 0
