"""A run over a parameter grid on Dask (``flexarm sweep``): the ADAM pair's or a configuration's."""

from __future__ import annotations

import argparse

from flexarm.cli.common import TORSION_HELP, add_model_options, add_torsion_option

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "sweep"

_DESCRIPTION = (
    "Run the section-6 experiment on the ADAM pair (no argument), or the task "
    "of a pair configuration CONFIG.toml as flexarm run runs it, at every point of a grid "
    "on a Dask cluster; write sweep.csv and sweep.png, with the run's and the linear "
    "loop's stability verdict per point. ADAM's names: the Experiment fields (K_zp, K_hp, "
    "K_i, control_period, internal_force, duration, ...), object_mass [kg], "
    "stiffness_scale [-] and joint2.stiffness, joint4.stiffness, joint6.stiffness "
    "[N m/rad] (that joint of both arms flexible). A configuration's names: any numeric key by its dotted name: "
    "task.K_hp, servo.K_sv, qp.position_gain, grasp.friction_coefficient, object.mass, "
    "task.internal_force[0] (a list's element), arm[0].velocity_scale (one arm), "
    "arm.panda_link4.EI (that link of every arm; arm[1].panda_link4.EI: of arm 1 only), "
    "arm.panda_joint2.stiffness (a [[arm.joint]] table's, likewise); "
    "ADAM's names work there too (K_hp is task.K_hp, object_mass object.mass, "
    "stiffness_scale every link's EI and GJ). A folder that holds an interrupted sweep "
    "resumes it. Exit status 0, 2 on an input error."
)


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``sweep`` subcommand's options."""
    p = sub.add_parser(
        "sweep",
        help="run the section-6 experiment, or a configuration's task, over a parameter grid "
        "on Dask (stability maps)",
        description=_DESCRIPTION,
    )
    p.add_argument(
        "config",
        nargs="?",
        metavar="CONFIG.toml",
        help="pair configuration (as flexarm run takes it; flexarm: and example-robot-data: "
        "paths work) (default: none, the built-in ADAM pair)",
    )
    p.add_argument(
        "--grid",
        action="append",
        metavar="NAME=VALUES",
        help="an axis: NAME=v1,v2,... or NAME=start:stop:count, NAME a grid name or a "
        "configuration's key (repeat for more axes; default: none)",
    )
    p.add_argument(
        "--law",
        choices=("paper", "integral"),
        help="force law (default: paper for the ADAM pair, the configuration's [task] law)",
    )
    add_model_options(p, "paper", arms=True)
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="worker processes on this machine (default: its cores)"
    )
    where.add_argument(
        "--scheduler",
        help="address of a running Dask scheduler, tcp://host:port (default: this machine's cores)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        help="wall-time bound per point [s] (default: %(default)s)",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--quiet", action="store_true", help="no progress bar (the result is still printed)"
    )
    add_torsion_option(p, TORSION_HELP)
    return p


def handle(args) -> int:
    from flexarm.control.config.arms import resolve_arms
    from flexarm.control.sweep import StabilityBounds, run_sweep
    from flexarm.exceptions import InvalidInputError
    from flexarm.input_checks import check_output_dir

    if args.config is not None and not args.config.endswith(".toml"):
        raise InvalidInputError(
            "CONFIG", args.config, "a pair configuration ending in .toml (a sweep runs a pair)"
        )
    config = resolve_arms(args.config).source  # None: the ADAM pair
    result = run_sweep(
        args.grid or [],
        check_output_dir("--out", args.out),
        config=config,
        law=args.law,
        model=args.model,
        segments=args.segments,
        bounds=StabilityBounds(max_wall_time=args.time_limit),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        torsion=args.torsion or None,
    )
    n_bad = sum(not r.metrics.stable for r in result.points)
    print(
        f"{len(result.points)} points ({result.computed} run, {result.reused} reused), "
        f"{n_bad} unstable; wrote {result.csv_path}, {result.png_path}"
    )
    return 0
