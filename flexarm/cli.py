"""Command-line interface of flexarm: ``make-flexible``, ``info``, ``reproduce``, ``modes``,
``validate``, ``run``, ``view``, ``sweep`` (``flexarm --help`` lists them)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .exceptions import FlexarmError

__all__ = ["main"]

#: ``flexarm --help``'s description.
DESCRIPTION = (
    "flexarm: flexible arms from rigid URDFs, two of them holding an object, their "
    "closed-chain dynamics and hybrid position/force control. 'flexarm COMMAND --help' "
    "lists a command's options, each with its default and unit."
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


#: The handler of each subcommand (:mod:`flexarm.cli_parser` adds their options).
HANDLERS = {
    "make-flexible": _cmd_make_flexible,
    "info": _cmd_info,
    "reproduce": _cmd_reproduce,
    "modes": _cmd_modes,
    "validate": _cmd_validate,
    "run": _cmd_run,
    "view": _cmd_view,
    "sweep": _cmd_sweep,
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexarm`` command (:mod:`flexarm.cli_parser`)."""
    from .cli_parser import build_parser as _build

    return _build(HANDLERS, DESCRIPTION)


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
