"""Command-line interface of flexarm: ``make-flexible``, ``info``, ``reproduce``, ``modes``,
``validate``, ``run``, ``view``, ``sweep`` (``flexarm --help`` lists them)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .exceptions import FlexarmError

__all__ = ["main"]


def _cmd_make_flexible(args) -> int:
    from .spec import load_specs
    from .urdf_swap import make_flexible

    specs = load_specs(args.spec, model=args.model, segments=args.segments)
    make_flexible(args.urdf, specs, output=args.output)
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
    print("  gravity sag at the posture [mm]:", np.array2string(1e3 * sag, precision=3))
    modes = locked_joint_modes(fm, eq.q)
    print(
        "  locked-joint natural frequencies [Hz]:",
        np.array2string(modes.frequencies[:8], precision=2),
    )
    return 0


def _cmd_reproduce(args) -> int:
    from .control.reproduce import reproduce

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
    reproduce(
        out_dir=Path(args.out),
        progress=not args.quiet,
        model=args.model,
        segments=args.segments,
        plant=args.plant,
        joints=args.joints,
        grasp=args.grasp,
        contact=contact,
        internal_force=args.internal_force,
        internal_moment=args.internal_moment,
    )
    return 0


def _cmd_modes(args) -> int:
    import json

    from .adam.system import adam_system
    from .control.linear_loop import modal_analysis

    analysis = modal_analysis(adam_system(model=args.model, segments=args.segments))
    titles = {
        "locked": "joints locked",
        "servo": "servo loop closed, controller off",
        "loop": "sampled loop with the hybrid controller (paper law, 15 ms)",
    }
    print(f"ADAM pair at rest, link model {args.model!r}: natural frequencies [Hz]")
    for table in (analysis.locked, analysis.servo, analysis.loop):
        print(f"\n{titles[table.case]}")
        head = f"  {'mode':>4s}  {'f [Hz]':>12s}  {'zeta':>10s}  kind"
        print(head + ("        |z|" if table.magnitudes is not None else ""))
        for i, (f, zeta, kind) in enumerate(
            zip(table.frequencies, table.damping_ratios, table.kinds, strict=True)
        ):
            line = f"  {i + 1:4d}  {f:12.6g}  {zeta:10.5f}  {kind:11s}"
            if table.magnitudes is not None:
                line += f"  {table.magnitudes[i]:.6f}"
            print(line)
    print(f"\nsampled loop spectral radius: {analysis.loop_spectral_radius:.6f}")
    if args.json:
        data = {
            "system": "adam",
            "model": args.model,
            "segments": args.segments,
            **analysis.to_dict(),
        }
        Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _cmd_validate(args) -> int:
    from .control.scenario import Experiment
    from .control.validate import validate

    experiment = Experiment(duration=1.5) if args.quick else None
    validate(out_dir=Path(args.out), experiment=experiment)
    return 0


def _add_model_options(p, default_model) -> None:
    from .spec import LINK_MODELS

    p.add_argument(
        "--model",
        choices=LINK_MODELS,
        default=default_model,
        help="link model: paper (Fig. 5 lumped springs), beam (cantilever-consistent pivot), "
        "beam2 (deflection and slope per plane), precise (segmented reference)"
        + ("" if default_model is None else f" (default: {default_model})"),
    )
    p.add_argument(
        "--segments",
        type=int,
        default=None if default_model is None else 10,
        help="segments per link of the precise model (default: 10)",
    )


def _cmd_run(args) -> int:
    from .control.pair import run_pair

    out = run_pair(args.config, args.out, law=args.law, progress=not args.quiet)
    n_bad = int(out.result.limit_violations.max(initial=0))
    if n_bad:
        k = int(out.result.limit_violations.astype(bool).sum())
        print(
            f"flexarm: warning: up to {n_bad} joint(s) left their limits, at {k} samples "
            "(column limit_violations of run.csv)",
            file=sys.stderr,
        )
    print("wrote " + ", ".join(str(p) for p in out.files.values()))
    return 0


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


def _spec_keys_help() -> str:
    """The spec file's keys, read from :class:`flexarm.spec.FlexibleLinkSpec` itself."""
    import dataclasses
    import inspect

    from .spec import FlexibleLinkSpec

    doc = inspect.getdoc(FlexibleLinkSpec) or ""
    described = {}
    current = None
    for line in doc.split("Attributes:", 1)[-1].splitlines():
        head = line.strip().split(":", 1)
        if line.startswith("    ") and not line.startswith("        ") and len(head) == 2:
            current = head[0].strip()
            described[current] = head[1].strip()
        elif current and line.strip():
            described[current] += " " + line.strip()
    fields = dataclasses.fields(FlexibleLinkSpec)
    width = max(len(f.name) for f in fields) + 1
    rows = []
    for f in fields:
        default = "required" if f.default is dataclasses.MISSING else f"default {f.default!r}"
        rows.append(f"  {f.name:{width}s}({default}) {described.get(f.name, '')}")
    rows.append(f"  {'EI':{width}s}shorthand for EI_y = EI_z = EI")
    return "keys of each [[link]] table of the spec file:\n" + "\n".join(rows)


def _cmd_sweep(args) -> int:
    from .control.sweep import StabilityBounds, run_sweep

    result = run_sweep(
        args.grid or [],
        args.out,
        law=args.law,
        model=args.model,
        segments=args.segments,
        bounds=StabilityBounds(max_wall_time=args.time_limit),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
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
        description="Split the links named in SPEC at the tip of their elastic part and "
        "insert passive prismatic spring joints; the spring data travels inside the URDF.",
        epilog=_spec_keys_help() + "\n\nexample: urdf/adam_arm_spec.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("urdf", help="rigid-arm URDF")
    p.add_argument("--spec", required=True, help="TOML file with one [[link]] table per link")
    p.add_argument("-o", "--output", required=True, help="flexible URDF to write")
    _add_model_options(p, None)
    p.set_defaults(func=_cmd_make_flexible)

    p = sub.add_parser("info", help="print the ADAM arm's springs, sag and frequencies")
    _add_model_options(p, "paper")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser(
        "reproduce",
        help="run the paper's section-6 experiment on ADAM (paper and integral laws)",
    )
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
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
        help="closed-chain dynamics (default) or the linear ZOH model of eq. 34",
    )
    p.add_argument(
        "--grasp",
        choices=("rigid", "compliant"),
        default="rigid",
        help="rigid: the hands welded to the box (default); compliant: the box a free body "
        "held by friction (contact stiffness, Coulomb friction; adds slip columns)",
    )
    p.add_argument("--mu", type=float, default=None, help="friction coefficient (default 0.2)")
    p.add_argument(
        "--contact-stiffness",
        type=float,
        default=None,
        help="contact stiffness, normal and tangential [N/m] (default 1e4)",
    )
    p.add_argument("--internal-force", type=float, default=None, help="desired F_rx [N] (10)")
    p.add_argument("--internal-moment", type=float, default=None, help="desired N_rz [N m] (0.5)")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "modes",
        help="print the ADAM pair's modal table at rest (locked / servo / sampled loop)",
    )
    _add_model_options(p, "paper")
    p.add_argument("--json", metavar="FILE", help="also write the table as JSON")
    p.set_defaults(func=_cmd_modes)

    p = sub.add_parser(
        "validate",
        help="compare the link models (paper, beam, beam2, precise) with beam theory",
        description="Single clamped links against Euler-Bernoulli closed forms, the ADAM "
        "arm's locked-joint frequencies and the section-6 experiment against the precise "
        "model with 20 segments. Prints the table, writes validate.csv and validate.png.",
    )
    p.add_argument("--out", default="validation", help="output folder (default: validation)")
    p.add_argument(
        "--quick", action="store_true", help="run the experiment for 1.5 s instead of 6 s"
    )
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser(
        "run",
        help="build a pair from a TOML configuration and run its task",
        description="Build the two flexible arms, the object and the grasp of CONFIG, run the "
        "task and write run.csv, run.png, the flexible URDFs and a playback for `flexarm view`.",
        epilog="examples: examples/panda_pair.toml (two flexible Pandas from "
        "example-robot-data), examples/ur5_pair.toml (two flexible UR5s), "
        "examples/adam_pair.toml (the paper's ADAM pair; its run.csv is "
        "`flexarm reproduce`'s paper.csv). The keys are described in flexarm.control.config.",
    )
    p.add_argument("config", help="pair configuration (TOML), e.g. examples/panda_pair.toml")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--law", choices=("paper", "integral"), help="override the task's law")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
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
        help="magnification of the deflections, from 1 to the run's maximum (default: the "
        "run's largest deflection shown at 3 %% of the scene's size; both shown in the page)",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port, 1-65535 (default 8080)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1: real time)")
    p.add_argument(
        "--geometry",
        choices=("visual", "collision"),
        default="visual",
        help="draw the URDF's visual meshes (default) or its collision shapes (quicker)",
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
        help="an axis: NAME=v1,v2,... or NAME=start:stop:count (repeat for more axes)",
    )
    p.add_argument("--law", default="paper", help="paper or integral (default: paper)")
    _add_model_options(p, "paper")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="worker processes of a local cluster (default: CPU count)"
    )
    where.add_argument("--scheduler", help="address of a running Dask scheduler, tcp://host:port")
    p.add_argument("--time-limit", type=float, default=120.0, help="wall-time bound per point [s]")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``flexarm`` command."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except FlexarmError as exc:
        print(f"flexarm: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
