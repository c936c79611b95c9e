"""Command-line interface of flexarm: ``make-flexible``, ``info``, ``reproduce``, ``modes``,
``validate``, ``run``, ``view``, ``sweep`` (``flexarm --help`` lists them)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cli_help import RUN_EPILOG, spec_keys_help
from .exceptions import FlexarmError

__all__ = ["main"]

_TORSION_HELP = (
    "give beam / beam2 / beam2c links a twist coordinate (a revolute joint about the link "
    "axis, stiffness GJ/l)"
)


def _package_path(value: str, field: str) -> str:
    """``value`` with a ``flexarm:<folder>/<file>`` path resolved to the installed file."""
    from .package_files import PACKAGE_PREFIX, package_file

    return str(package_file(value, field)) if value.startswith(PACKAGE_PREFIX) else value


def _cmd_make_flexible(args) -> int:
    from .spec import load_specs
    from .urdf_swap import make_flexible
    from .validation import check_output_file

    check_output_file("--output", args.output)
    urdf, spec = _package_path(args.urdf, "URDF"), _package_path(args.spec, "--spec")
    specs = load_specs(spec, model=args.model, segments=args.segments, torsion=args.torsion or None)
    make_flexible(urdf, specs, output=args.output)
    from .model import FlexibleModel

    fm = FlexibleModel.from_urdf(args.output)
    models = sorted({s.model for s in fm.links})
    print(
        f"wrote {args.output} ({len(specs)} flexible links, {fm.n_e} springs, "
        f"model {', '.join(models)})"
    )
    return 0


def _cmd_info(args) -> int:
    from .adam import PARAMS, adam_arm_model
    from .mechanics import locked_joint_modes, static_equilibrium

    fm = adam_arm_model(model=args.model, segments=args.segments)
    q = fm.neutral()
    q[fm.theta_idx_v] = PARAMS.value("posture_arm1")
    model = "" if args.model == "paper" else f", {args.model} model"
    print(f"ADAM arm (joints 2, 4, 6; links 3 and 5 flexible{model})")
    shown = fm.springs if fm.n_e <= 8 else fm.springs[:3]
    for s in shown:
        revolute = (
            fm.model.joints[fm.model.getJointId(s.joint)].shortname().startswith("JointModelR")
        )
        k_unit, c_unit = ("N m/rad", "N m s/rad") if revolute else ("N/m", "N s/m")
        print(
            f"  spring {s.joint:14s} k = {s.stiffness:10.1f} {k_unit}   "
            f"c = {s.damping:6.3f} {c_unit}"
        )
    if len(shown) < fm.n_e:
        print(f"  ... {fm.n_e} springs in all")
    eq = static_equilibrium(fm, q)
    sag = fm.tip_deflections(eq.q)
    print("  gravity sag at the posture (tip deflection along each bending axis):")
    for k, spec in enumerate(fm.links):
        axes = spec.axes or ("y", "z")
        print(
            f"    {spec.link}: {axes[0]} {1e3 * sag[2 * k]:7.3f} mm, "
            f"{axes[1]} {1e3 * sag[2 * k + 1]:7.3f} mm"
        )
    modes = locked_joint_modes(fm, eq.q)
    freqs = ", ".join(f"{f:.2f} Hz" for f in modes.frequencies[:8])
    print(f"  locked-joint natural frequencies: {freqs}")
    return 0


def _cmd_reproduce(args) -> int:
    from .control.reproduce import reproduce
    from .validation import check_output_dir

    contact = None
    if args.grasp == "compliant":
        from .contact import ContactParameters

        given = {}
        if args.mu is not None:
            given["friction_coefficient"] = args.mu
        if args.contact_stiffness is not None:
            given["normal_stiffness"] = args.contact_stiffness
        contact = ContactParameters(**given)
    elif args.mu is not None or args.contact_stiffness is not None:
        from .exceptions import InvalidInputError

        raise InvalidInputError("--grasp", args.grasp, "'compliant' with --mu/--contact-stiffness")
    if args.object_mass is not None:
        from .validation import check_positive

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
    return _report(done.summaries.values(), done.files.values())


def _report(summaries, files) -> int:
    """Print the summaries and the written files; the exit status (ended early or not)."""
    from .control.summary import EXIT_ENDED_EARLY, format_summary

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


def _cmd_modes(args) -> int:
    import json

    from .adam.system import adam_system
    from .control.linear_loop import modal_analysis
    from .modes import mode_character
    from .validation import check_output_file

    if args.json:
        check_output_file("--json", args.json)
    system = adam_system(model=args.model, segments=args.segments)
    analysis = modal_analysis(system)
    q0 = analysis.linearization.point.q
    chars = {
        t.case: mode_character(system.fmodel, t.shapes, q0)
        for t in (analysis.locked, analysis.servo, analysis.loop)
    }
    titles = {
        "locked": "joints locked",
        "servo": "servo loop closed, controller off",
        "loop": "sampled loop with the hybrid controller (paper law, 15 ms)",
    }
    print(f"ADAM pair at rest, link model {args.model!r}: natural frequencies [Hz]")
    for table in (analysis.locked, analysis.servo, analysis.loop):
        print(f"\n{titles[table.case]}")
        head = f"  {'mode':>4s}  {'f [Hz]':>12s}  {'zeta':>10s}  kind"
        head += "        |z|" if table.magnitudes is not None else ""
        print(head + "  strain energy (in-plane, out-of-plane bending, twist)")
        for i, (f, zeta, kind) in enumerate(
            zip(table.frequencies, table.damping_ratios, table.kinds, strict=True)
        ):
            line = f"  {i + 1:4d}  {f:12.6g}  {zeta:10.5f}  {kind:11s}"
            if table.magnitudes is not None:
                line += f"  {table.magnitudes[i]:.6f}"
            print(line + "  " + chars[table.case].label(i))
    print(f"\nsampled loop spectral radius: {analysis.loop_spectral_radius:.6f}")
    if args.json:
        data = {
            "system": "adam",
            "model": args.model,
            "segments": args.segments,
            **analysis.to_dict(),
        }
        for case, char in chars.items():
            for i, row in enumerate(data[case]["modes"]):
                row["character"] = char.to_dict(i)
        Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _cmd_validate(args) -> int:
    from .control.scenario import Experiment
    from .control.validate import validate
    from .validation import check_output_dir

    experiment = Experiment(duration=1.5) if args.quick else None
    validate(
        out_dir=check_output_dir("--out", args.out),
        experiment=experiment,
        torsion_only=args.torsion,
    )
    return 0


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


def _cmd_run(args) -> int:
    from .control.pair import run_pair
    from .validation import check_output_dir

    if args.template:
        from .control.template import config_template

        print(config_template(), end="")
        return 0
    if args.config is None or args.out is None:
        from .exceptions import InvalidInputError

        missing = "CONFIG" if args.config is None else "--out"
        raise InvalidInputError(missing, None, "a value (flexarm run CONFIG --out DIR)")
    config = _package_path(args.config, "config")
    out = run_pair(
        config, check_output_dir("--out", args.out), law=args.law, progress=not args.quiet
    )
    if out.summary.limit_violations:
        print(
            f"flexarm: warning: up to {out.summary.limit_violations} joint(s) left their "
            f"limits, at {out.summary.limit_samples} samples (column limit_violations of run.csv)",
            file=sys.stderr,
        )
    return _report([out.summary], out.files.values())


def _cmd_view(args) -> int:
    from .control.viewer import view_run

    view_run(
        args.run_dir,
        factor=args.factor,
        host=args.host,
        port=args.port,
        speed=args.speed,
        geometry=args.geometry,
        names={"factor": "--factor", "host": "--host", "port": "--port", "speed": "--speed"},
    )
    return 0


def _cmd_sweep(args) -> int:
    from .control.sweep import StabilityBounds, run_sweep
    from .validation import check_output_dir

    result = run_sweep(
        args.grid or [],
        check_output_dir("--out", args.out),
        law=args.law,
        model=args.model,
        segments=args.segments,
        bounds=StabilityBounds(max_wall_time=args.time_limit),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        torsion=args.torsion,
    )
    n_bad = sum(not r.metrics.stable for r in result.points)
    print(
        f"{len(result.points)} points ({result.computed} run, {result.reused} reused), "
        f"{n_bad} unstable; wrote {result.csv_path}, {result.png_path}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexarm`` command."""
    parser = argparse.ArgumentParser(prog="flexarm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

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
    p.set_defaults(func=_cmd_make_flexible)

    p = sub.add_parser(
        "info",
        help="print the ADAM arm's springs, sag and frequencies",
        description="The springs (stiffness, damping) of one ADAM arm, its tip sag under "
        "gravity at the experiment's posture [mm] and its locked-joint natural frequencies "
        "[Hz].",
    )
    _add_model_options(p, "paper")
    p.set_defaults(func=_cmd_info)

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
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "modes",
        help="print the ADAM pair's modal table at rest (locked / servo / sampled loop)",
    )
    _add_model_options(p, "paper")
    p.add_argument(
        "--json", metavar="FILE", help="also write the table as JSON (default: not written)"
    )
    p.set_defaults(func=_cmd_modes)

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
    p.set_defaults(func=_cmd_validate)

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
    p.set_defaults(func=_cmd_run)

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
    p.set_defaults(func=_cmd_view)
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
    p.set_defaults(func=_cmd_sweep)
    return parser


def _check_size_options(args) -> None:
    """``--segments`` in range, and the ADAM model it asks for within the machine's memory."""
    from .sizes import MAX_SEGMENTS, check_pair_size
    from .validation import check_integer

    if getattr(args, "segments", None) is None:
        return
    check_integer("--segments", args.segments, 1, MAX_SEGMENTS)
    if args.command in ("info", "reproduce", "modes", "sweep") and args.model:
        arm = args.command == "info"
        check_pair_size("--segments", args.model, args.segments, 2 if arm else 4, 3 if arm else 6)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _user_error(exc: BaseException) -> str | None:
    """The one-line message of an error the user caused, ``None`` for flexarm's own bugs."""
    if isinstance(exc, FlexarmError):
        return str(exc)
    if isinstance(exc, UnicodeError):
        return f"a file is not UTF-8 text: {exc}"
    if isinstance(exc, OSError):
        where = f" {exc.filename!r}" if exc.filename else ""
        return f"cannot access{where}: {exc.strerror or exc}"
    if isinstance(exc, MemoryError):
        return "out of memory (the model, run or grid is too large for this machine)"
    return None


def _show_warning(message, category, filename, lineno, file=None, line=None):
    name = "warning" if issubclass(category, UserWarning) else category.__name__
    print(f"flexarm: {name}: {_one_line(message)}", file=sys.stderr)


def main(argv=None) -> int:
    """Entry point of the ``flexarm`` command.

    Every error a user can cause (a :class:`~flexarm.exceptions.FlexarmError`,
    a file-system or decoding error, running out of memory) ends as one line
    ``flexarm: error: ...`` on stderr and exit status 2; warnings are one line
    each. A traceback means a bug of flexarm.
    """
    args = build_parser().parse_args(argv)
    import warnings

    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        _check_size_options(args)
        return args.func(args)
    except KeyboardInterrupt:
        print("flexarm: interrupted", file=sys.stderr)
        return 130
    except (FlexarmError, OSError, UnicodeError, MemoryError) as exc:
        message = _user_error(exc)
        print(f"flexarm: error: {_one_line(message)}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = shown


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
