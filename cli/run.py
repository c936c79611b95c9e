"""A pair from a TOML configuration, built and run (``flexarm run``)."""

from __future__ import annotations

import argparse
import sys

from flexarm.cli.common import report_runs
from flexarm.cli.help_text import EXIT_STATUSES, RUN_EPILOG
from flexarm.package_files import input_path

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "run"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``run`` subcommand's options."""
    p = sub.add_parser(
        "run",
        help="build a pair from a TOML configuration and run its task",
        description="Build the two flexible arms, the object and the grasp of CONFIG, run the "
        "task, print the summary (asked against reached) and write run.csv, run.png, the "
        "flexible URDFs and a playback for `flexarm view`. " + EXIT_STATUSES,
        epilog=RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "config",
        nargs="?",
        help="pair configuration (TOML), e.g. examples/panda_pair.toml or "
        "flexarm:examples/adam_pair.toml",
    )
    p.add_argument(
        "--out",
        help="output folder (default: results/<CONFIG's name without .toml>, as `flexarm "
        "reproduce` writes to results)",
    )
    p.add_argument(
        "--template",
        action="store_true",
        help="print an annotated configuration (every section and key, SI units) and exit",
    )
    p.add_argument(
        "--law",
        choices=("paper", "integral"),
        help="override the task's law (default: the configuration's [task] law)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (the summary and the written files are still printed)",
    )
    add_max_steps_option(p)
    return p


def add_max_steps_option(p) -> None:
    """``--max-steps``: the limit of the run's cost estimate (shared with ``reproduce``)."""
    from flexarm.control.scenario.run_cost import DEFAULT_MAX_STEPS

    p.add_argument(
        "--max-steps",
        type=float,
        default=DEFAULT_MAX_STEPS,
        help="most physics steps a run may take, rest start included ((rest_time + duration) "
        "/ physics_step); a longer run is refused before it starts with its estimate "
        "(default: %(default).0e)",
    )


def default_out(config: str) -> str:
    """``results/<name>`` for a configuration path or ``flexarm:`` name (``--out``'s default)."""
    from pathlib import PurePath

    name = PurePath(config.split(":", 1)[-1]).stem or "run"
    return str(PurePath("results") / name)


def handle(args) -> int:
    from flexarm.control.config.pair import run_pair
    from flexarm.input_checks import check_output_dir

    if args.template:
        from flexarm.control.config.template import config_template

        print(config_template(), end="")
        return 0
    if args.config is None:
        from flexarm.exceptions import InvalidInputError

        raise InvalidInputError("CONFIG", None, "a value (flexarm run CONFIG [--out DIR])")
    config = input_path(args.config, "config")
    out_dir = check_output_dir("--out", default_out(args.config) if args.out is None else args.out)
    out = run_pair(config, out_dir, law=args.law, progress=not args.quiet, max_steps=args.max_steps)
    ex = out.summary.excursions
    if ex is not None and (ex[0] or ex[2]):
        print(
            f"flexarm: warning: joints left their limits: {ex[0]} joint-samples outside a "
            f"position limit, {ex[2]} above a velocity limit (see the summary; column "
            "limit_violations of run.csv)",
            file=sys.stderr,
        )
    elif out.summary.limit_violations:
        print(
            f"flexarm: warning: up to {out.summary.limit_violations} joint(s) left their "
            f"limits, at {out.summary.limit_samples} samples (column limit_violations of run.csv)",
            file=sys.stderr,
        )
    return report_runs([out.summary], out.files.values())
