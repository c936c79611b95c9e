"""What several subcommands share: the arms argument, the link-model options, paths, the run report."""

from __future__ import annotations

import sys

__all__ = [
    "ARMS_HELP",
    "TORSION_HELP",
    "add_arms_arguments",
    "add_model_options",
    "add_torsion_option",
    "named_arms",
    "report_runs",
]

#: The arms argument's help, shared by every command that takes it.
ARMS_HELP = (
    "the arms: a pair configuration CONFIG.toml (as flexarm run takes it), or one arm's rigid "
    "URDF with --spec SPEC (as make-flexible takes them); flexarm: and example-robot-data: "
    "paths work (default: none, the built-in ADAM pair)"
)

TORSION_HELP = (
    "give beam / beam2 / beam2c links a twist coordinate (a revolute joint about the link "
    "axis, stiffness GJ/l)"
)


def add_model_options(p, default_model, arms: bool = False) -> None:
    """``--model`` and ``--segments``.

    Args:
        p: The subcommand's parser.
        default_model: The default link model (``None``: each link's own).
        arms: The command takes the arms argument: the defaults (``default_model``,
            10 segments) are the ADAM pair's; a configuration's or URDF's links keep
            their own unless the option is given (the parsed value is then ``None``).
    """
    from flexarm.spec import LINK_MODELS

    if arms:
        model_default = f"{default_model} for the ADAM pair, each link's own otherwise"
        segments_default = "10 for the ADAM pair, each link's own otherwise"
    elif default_model is None:
        model_default, segments_default = (
            "each link's model in the spec, else paper",
            ("the spec's, else 10"),
        )
    else:
        model_default, segments_default = "%(default)s", "%(default)s"
    p.add_argument(
        "--model",
        choices=LINK_MODELS,
        default=None if arms else default_model,
        help="link model of every flexible link: paper (the paper's two lumped springs, "
        "Fig. 5), beam (cantilever-consistent pivot), beam2 (deflection and slope per "
        "plane), beam2c (beam2's stiffness on a chord, better second mode), precise "
        f"(segmented reference) (default: {model_default})",
    )
    p.add_argument(
        "--segments",
        type=int,
        default=None if (arms or default_model is None) else 10,
        help="rigid segments per link of the precise model, an integer >= 1 (default: "
        f"{segments_default})",
    )


def add_arms_arguments(p, posture: bool = True) -> None:
    """The positional ``CONFIG.toml | URDF`` and ``--spec`` (and ``--posture``) of a command."""
    p.add_argument("arms", nargs="?", metavar="CONFIG.toml | URDF", help=ARMS_HELP)
    p.add_argument(
        "--spec",
        help="TOML spec file of the URDF's flexible links, one [[link]] table per link "
        "(required with a URDF; default: none)",
    )
    if posture:
        p.add_argument(
            "--posture",
            metavar="JOINT=VALUE,...",
            help="the URDF arm's joint values [rad or m], e.g. shoulder_lift_joint=-1.57,"
            "elbow_joint=1.57 (default: the URDF's neutral configuration, all zero)",
        )


def named_arms(args):
    """The :class:`~flexarm.control.config.arms.NamedArms` of a command's arguments."""
    from flexarm.control.config.arms import resolve_arms

    return resolve_arms(args.arms, args.spec, getattr(args, "posture", None))


def add_torsion_option(p, what: str) -> None:
    p.add_argument("--torsion", action="store_true", help=what)


def report_runs(summaries, files) -> int:
    """Print the summaries and the written files; the exit status (ended early or not)."""
    from flexarm.control.outputs.summary import EXIT_ENDED_EARLY, format_summary

    summaries = list(summaries)
    for summary in summaries:
        print(format_summary(summary))
    print("wrote " + ", ".join(str(p) for p in files))
    if any(s.ended_early for s in summaries):
        print(
            f"flexarm: a run ended early (exit status {EXIT_ENDED_EARLY}): "
            + "; ".join(f"{s.law}: {s.reason}" for s in summaries if s.ended_early),
            file=sys.stderr,
        )
        return EXIT_ENDED_EARLY
    return 0
