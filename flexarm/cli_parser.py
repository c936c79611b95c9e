"""The ``flexarm`` command's argument parser: one function per subcommand.

:func:`build_parser` takes the handlers (:mod:`flexarm.cli` owns them) and sets
each subcommand's ``func`` to its handler; the options, defaults and units of
every subcommand are here.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping

from .cli_help import RUN_EPILOG, spec_keys_help

__all__ = ["SUBCOMMANDS", "build_parser"]

_TORSION_HELP = (
    "give beam / beam2 / beam2c links a twist coordinate (a revolute joint about the link "
    "axis, stiffness GJ/l)"
)


def _add_model_options(p, default_model) -> None:
    from .spec import LINK_MODELS

    p.add_argument(
        "--model",
        choices=LINK_MODELS,
        default=default_model,
        help="link model of every flexible link: paper (the paper's two lumped springs, "
        "Fig. 5), beam (cantilever-consistent pivot), beam2 (deflection and slope per "
        "plane), beam2c (beam2's stiffness on a chord, better second mode), precise "
        "(segmented reference) (default: "
        + (
            "each link's model in the spec, else paper)"
            if default_model is None
            else "%(default)s)"
        ),
    )
    p.add_argument(
        "--segments",
        type=int,
        default=None if default_model is None else 10,
        help="rigid segments per link of the precise model, an integer >= 1 (default: "
        + ("the spec's, else 10)" if default_model is None else "%(default)s)"),
    )


def _add_torsion_option(p, what: str) -> None:
    p.add_argument("--torsion", action="store_true", help=what)


def _make_flexible_parser(sub) -> argparse.ArgumentParser:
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
    p.add_argument("urdf", help="rigid-arm URDF (or flexarm:urdf/adam_arm.urdf)")
    p.add_argument(
        "--spec",
        required=True,
        help="TOML file with one [[link]] table per link (or flexarm:urdf/adam_arm_spec.toml)",
    )
    p.add_argument("-o", "--output", required=True, help="flexible URDF to write")
    _add_model_options(p, None)
    _add_torsion_option(p, _TORSION_HELP + " (overrides the spec file's)")
    return p


def _info_parser(sub) -> argparse.ArgumentParser:
    """The ``info`` subcommand's options."""
    p = sub.add_parser(
        "info",
        help="print the ADAM arm's springs, sag and frequencies",
        description="The springs (stiffness, damping) of one ADAM arm, its tip sag under "
        "gravity at the experiment's posture [mm] and its locked-joint natural frequencies "
        "[Hz].",
    )
    _add_model_options(p, "paper")
    return p


def _reproduce_parser(sub) -> argparse.ArgumentParser:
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
    _add_model_options(p, "paper")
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
    _add_torsion_option(p, _TORSION_HELP)
    return p


def _modes_parser(sub) -> argparse.ArgumentParser:
    """The ``modes`` subcommand's options."""
    p = sub.add_parser(
        "modes",
        help="print the ADAM pair's modal table at rest (locked / servo / sampled loop)",
    )
    _add_model_options(p, "paper")
    p.add_argument(
        "--json", metavar="FILE", help="also write the table as JSON (default: not written)"
    )
    return p


def _validate_parser(sub) -> argparse.ArgumentParser:
    """The ``validate`` subcommand's options."""
    p = sub.add_parser(
        "validate",
        help="compare the link models (paper, beam, beam2, beam2c, with and without torsion, "
        "precise) with beam theory",
        description="Single clamped links against Euler-Bernoulli closed forms, the ADAM "
        "arm's locked-joint frequencies and the section-6 experiment against the precise "
        "model with 20 segments. Prints the table, writes validate.csv and validate.png.",
    )
    p.add_argument("--out", default="validation", help="output folder (default: %(default)s)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="run the experiment for 1.5 s instead of 6 s (default: off)",
    )
    _add_torsion_option(
        p,
        "compare only the models with a twist coordinate (beam and beam2 with torsion, "
        "precise); by default every model, with and without torsion",
    )
    return p


def _run_parser(sub) -> argparse.ArgumentParser:
    """The ``run`` subcommand's options."""
    p = sub.add_parser(
        "run",
        help="build a pair from a TOML configuration and run its task",
        description="Build the two flexible arms, the object and the grasp of CONFIG, run the "
        "task, print the summary (asked against reached) and write run.csv, run.png, the "
        "flexible URDFs and a playback for `flexarm view`. Exit status 0, 2 on an input "
        "error, 3 if the run ended early (the object lost).",
        epilog=RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "config",
        nargs="?",
        help="pair configuration (TOML), e.g. examples/panda_pair.toml or "
        "flexarm:examples/adam_pair.toml",
    )
    p.add_argument("--out", help="output folder (required to run; no default)")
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
    return p


def _view_parser(sub) -> argparse.ArgumentParser:
    """The ``view`` subcommand's options."""
    p = sub.add_parser(
        "view",
        help="play a run back in 3-D in the browser (viser)",
        description="Serve a 3-D view of the pair and the object of RUN_DIR (written by "
        "`flexarm run`) and play the run back, the flexible links drawn bent with their "
        "deflections magnified; the URL is printed once the scene is ready. See docs/viewer.md.",
    )
    p.add_argument("run_dir", help="folder written by `flexarm run`")
    p.add_argument(
        "--factor",
        type=float,
        default=None,
        help="magnification of the deflections [-], from 1 to the run's maximum (default: "
        "the run's largest deflection shown at 3 %% of the scene's size; both shown in the page)",
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default: %(default)s)"
    )
    p.add_argument(
        "--port", type=int, default=8080, help="TCP port, 1-65535 (default: %(default)s)"
    )
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="playback speed, simulated seconds per wall second [-] (default: %(default)s)",
    )
    p.add_argument(
        "--geometry",
        choices=("visual", "collision"),
        default="visual",
        help="draw the URDF's visual meshes or its collision shapes (quicker) "
        "(default: %(default)s)",
    )
    return p


def _sweep_parser(sub) -> argparse.ArgumentParser:
    """The ``sweep`` subcommand's options."""
    p = sub.add_parser(
        "sweep",
        help="run the section-6 experiment over a parameter grid on Dask (stability maps)",
        description="Run the section-6 experiment at every point of a grid on a Dask cluster; "
        "write sweep.csv and sweep.png. Names: the Experiment fields (K_zp, K_hp, K_i, "
        "control_period, internal_force, duration, ...), object_mass [kg] and "
        "stiffness_scale [-]. A folder that holds an interrupted sweep resumes it.",
    )
    p.add_argument(
        "--grid",
        action="append",
        metavar="NAME=VALUES",
        help="an axis: NAME=v1,v2,... or NAME=start:stop:count (repeat for more axes; "
        "default: none, the single default point)",
    )
    p.add_argument(
        "--law",
        default="paper",
        choices=("paper", "integral"),
        help="force law (default: %(default)s)",
    )
    _add_model_options(p, "paper")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="worker processes of a local cluster (default: CPU count)"
    )
    where.add_argument(
        "--scheduler",
        help="address of a running Dask scheduler, tcp://host:port (default: a local cluster)",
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
    _add_torsion_option(p, _TORSION_HELP)
    return p


#: Subcommand names and the functions that add their options, in ``--help`` order.
SUBCOMMANDS = (
    ("make-flexible", _make_flexible_parser),
    ("info", _info_parser),
    ("reproduce", _reproduce_parser),
    ("modes", _modes_parser),
    ("validate", _validate_parser),
    ("run", _run_parser),
    ("view", _view_parser),
    ("sweep", _sweep_parser),
)


def build_parser(handlers: Mapping[str, Callable], description: str) -> argparse.ArgumentParser:
    """The argument parser of the ``flexarm`` command.

    Args:
        handlers: Each subcommand's function (``args -> exit status``), by name.
        description: The command's ``--help`` description.
    """
    parser = argparse.ArgumentParser(prog="flexarm", description=description)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, add in SUBCOMMANDS:
        add(sub).set_defaults(func=handlers[name])
    return parser
