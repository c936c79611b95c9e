"""Calibrate an arm's model to its measured modes (``flexarm identify``)."""

from __future__ import annotations

import argparse

from flexarm.package_files import input_path

__all__ = ["NAME", "add_parser", "handle", "parse_payload_option"]

#: The subcommand.
NAME = "identify"

_DESCRIPTION = (
    "Fit the free parameters of one arm's flexible links (and an unknown payload) to modes "
    "measured with the joints locked (a tap test), at one or more postures. Measured modes "
    "pair with the model's by character where the file gives it, else by frequency order. "
    "Prints each parameter's nominal and identified value with its standard error, their "
    "correlations, what the data cannot separate, and each mode against the nominal and the "
    "calibrated model; writes the calibrated spec (ready for make-flexible and flexarm run). "
    "See docs/identify.md."
)
_MEASURED = """measured file (TOML):
  [[posture]]
  name = "straight"
  joints = { joint2 = 0.0, joint4 = 0.0 }   # [rad]; joints not named stay at 0
  [[posture.mode]]
  frequency = 6.123        # [Hz]
  damping = 0.021          # damping ratio [-], optional
  character = "in-plane"   # optional: in-plane | out-of-plane | twist | joint

free parameters: <link>.EI (both bending axes) [N m^2], <link>.GJ [N m^2],
<link>.damping_ratio [-], payload.mass [kg] (with --payload or a [payload] table),
<joint>.stiffness [N m/rad], <joint>.damping [N m s/rad] (a [[joint]] of the spec)"""


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``identify`` subcommand's options."""
    from flexarm.spec import LINK_MODELS

    p = sub.add_parser(
        NAME,
        help="calibrate an arm's flexible links to measured modes (tap test)",
        description=_DESCRIPTION,
        epilog=_MEASURED,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "urdf",
        help="the arm's rigid URDF (or flexarm:..., example-robot-data:...); or a pair "
        "configuration (CONFIG.toml, as flexarm run takes) to fit to a measured run",
    )
    p.add_argument(
        "--spec",
        help="the arm's spec (TOML): the nominal values (required with a URDF; default: none, "
        "a configuration names its arms' specs)",
    )
    p.add_argument(
        "--measured",
        required=True,
        help="the measured modes (TOML, see below), or with a configuration a CSV of measured "
        "columns named as flexarm writes them (run.csv)",
    )
    p.add_argument("--free", required=True, help="comma-separated parameters to fit (see below)")
    p.add_argument(
        "--model",
        choices=LINK_MODELS,
        default="precise",
        help="link model fitted (default: %(default)s; the lumped models cannot represent "
        "every mode: docs/identify.md)",
    )
    p.add_argument(
        "--segments", type=int, default=10, help="segments of the precise model (default: 10)"
    )
    p.add_argument(
        "--torsion",
        action="store_true",
        help="twist coordinates for beam / beam2 / beam2c (default: off)",
    )
    p.add_argument(
        "--payload",
        metavar="FRAME:X,Y,Z",
        help="an unknown point mass at X,Y,Z [m] in FRAME's coordinates (a rigid link); its "
        "mass is payload.mass [kg], nominal 0 (default: the spec's [payload], else none)",
    )
    p.add_argument(
        "--frequency-noise",
        type=float,
        default=0.005,
        help="relative noise of a measured frequency [-] (default: %(default)s)",
    )
    p.add_argument("-o", "--output", required=True, help="the calibrated spec to write (TOML)")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON (default: none)")
    return p


def parse_payload_option(text: str, spec_payload=None):
    """``FRAME:X,Y,Z`` as a :class:`~flexarm.payload.Payload` (the spec's mass if the same place).

    Raises:
        InvalidInputError: not ``FRAME:X,Y,Z`` with three numbers (field ``--payload``).
    """
    from flexarm.exceptions import InvalidInputError
    from flexarm.payload import Payload

    frame, sep, xyz = str(text).partition(":")
    parts = xyz.split(",")
    try:
        position = tuple(float(x) for x in parts)
    except ValueError:
        position = ()
    if not sep or not frame or len(position) != 3:
        raise InvalidInputError("--payload", text, "FRAME:X,Y,Z (a link and three numbers [m])")
    same = spec_payload is not None and spec_payload.frame == frame
    mass = spec_payload.mass if same and spec_payload.position == position else 0.0
    try:
        return Payload(frame, position, mass)
    except InvalidInputError as exc:
        raise InvalidInputError("--payload", text, exc.expected) from exc


def handle(args) -> int:
    from flexarm.input_checks import check_output_file

    check_output_file("--output", args.output)
    if args.json:
        check_output_file("--json", args.json)
    if str(args.urdf).endswith(".toml"):
        return _handle_run(args)
    return _handle_modes(args)


def _handle_modes(args) -> int:
    """One arm (URDF + spec) against measured modes."""
    from flexarm.exceptions import InvalidInputError
    from flexarm.identify import format_report, identify, load_measured, write_report, write_spec
    from flexarm.joint_spec import load_arm_spec
    from flexarm.payload import load_payload

    if args.spec is None:
        raise InvalidInputError(
            "--spec", None, "the arm's spec file (flexarm identify URDF --spec SPEC)"
        )
    urdf, spec = input_path(args.urdf, "URDF"), input_path(args.spec, "--spec")
    arm_spec = load_arm_spec(spec)
    payload = load_payload(spec)
    if args.payload:
        payload = parse_payload_option(args.payload, payload)
    result = identify(
        urdf, list(arm_spec.links), load_measured(args.measured), args.free, payload=payload,
        model=args.model, segments=args.segments, torsion=args.torsion or None,
        frequency_noise=args.frequency_noise, joints=arm_spec.joints,
    )  # fmt: skip
    print(format_report(result, f"identify {args.urdf}"))
    header = (
        f"Calibrated by flexarm identify from {args.measured} (free: {args.free}).\n"
        f"Nominal spec: {args.spec}; link model {result.model}."
    )
    written = [write_spec(args.output, result.specs, result.payload, header, result.joints)]
    if args.json:
        written.append(write_report(result, args.json))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _handle_run(args) -> int:
    """A pair configuration against a measured run (CSV)."""
    import json
    from pathlib import Path

    from flexarm.control.config.fit_run import format_run_fit, identify_run, run_fit_dict
    from flexarm.identify import write_spec

    config = input_path(args.urdf, "config")
    fit = identify_run(config, args.measured, args.free)
    print(format_run_fit(fit, f"identify {args.urdf}"))
    header = f"Calibrated by flexarm identify from the run {args.measured} (free: {args.free})."
    out = Path(args.output)
    written = [write_spec(out, fit.specs[0], None, header)]
    if fit.specs[1] != fit.specs[0]:
        written.append(write_spec(out.with_name(out.stem + "_arm2" + out.suffix), fit.specs[1]))
    if args.json:
        Path(args.json).write_text(json.dumps(run_fit_dict(fit), indent=2) + "\n")
        written.append(Path(args.json))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
