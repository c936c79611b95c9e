"""The modal table at rest (``flexarm modes``): of the ADAM pair, a configuration's pair or one arm.

A pair (no argument: ADAM, the default; ``CONFIG.toml``: the configuration's)
gets three tables at its rest posture, joints locked, servo loop closed with the
controller off, and the sampled loop with the hybrid controller
(:func:`flexarm.control.scenario.linear_loop.modal_analysis`); one arm
(``URDF --spec SPEC [--posture ...]``) its joints locked at the static
equilibrium of its posture (:meth:`flexarm.one_arm.OneArm.locked_modes`) and, with
flexible joints, its motors free (no servo, :meth:`~flexarm.one_arm.OneArm.free_modes`). With flexible
joints (``[[joint]]`` tables, :mod:`flexarm.joint_spec`) a pair gets a fourth
table, its motors free. The columns are :mod:`flexarm.control.outputs.mode_table`'s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flexarm.cli.common import add_arms_arguments, add_model_options, named_arms
from flexarm.cli.help_text import MODES_DESCRIPTION

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "modes"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``modes`` subcommand's options."""
    p = sub.add_parser(
        "modes",
        help="print the modal table at rest: the ADAM pair's, a configuration's pair's "
        "(locked / servo / sampled loop) or one arm's (joints locked)",
        description=MODES_DESCRIPTION,
    )
    add_arms_arguments(p)
    add_model_options(p, "paper", arms=True)
    p.add_argument(
        "--json", metavar="FILE", help="also write the table as JSON (default: not written)"
    )
    return p


_TITLES = {
    "locked": "joints locked",
    "servo": "servo loop closed, controller off",
    "free": "motors free (no servo)",
}


def _loop_title(law: str, period: float, controller) -> str:
    title = f"sampled loop with the hybrid controller ({law} law, {1e3 * period:g} ms)"
    if controller is not None:
        title += f"; the configuration's controller {controller!r} is not linearised"
    return title


def _pair_tables(named, args):
    """``(title, system, analysis, loop title, JSON header)`` of the ADAM pair or a configuration's."""
    from flexarm.control.scenario.linear_loop import modal_analysis

    if named.kind == "adam":
        from flexarm.adam.system import adam_system

        model, segments = args.model or "paper", 10 if args.segments is None else args.segments
        system = adam_system(model=model, segments=segments)
        title = f"ADAM pair at rest, link model {model!r}: natural frequencies [Hz]"
        header = {"system": "adam", "model": model, "segments": segments}
        return title, system, modal_analysis(system), _loop_title("paper", 0.015, None), header
    from flexarm.control.config.arms import override_links
    from flexarm.control.config.pair import build_pair

    config = override_links(named.config, args.model, args.segments)
    pair = build_pair(config)
    exp = config.experiment
    analysis = modal_analysis(pair.system, pair.servo, exp, config.law)
    controller = config.controller or ("qp" if config.qp_options else None)
    title = f"{config.name} ({named.source.name}) at rest: natural modes"
    header = {"system": str(named.source), "name": config.name, "model": args.model}
    header["segments"] = args.segments
    loop = _loop_title(config.law, exp.control_period, controller)
    return title, pair.system, analysis, loop, header


def _pair(named, args) -> dict:
    from flexarm.control.outputs.mode_table import format_modal_table
    from flexarm.modes import mode_character

    title, system, analysis, loop_title, header = _pair_tables(named, args)
    q0 = analysis.linearization.point.q
    tables = (analysis.locked, analysis.servo)
    tables += (analysis.free,) if analysis.free is not None else ()
    tables += (analysis.loop,)
    chars = {t.case: mode_character(system.fmodel, t.shapes, q0) for t in tables}
    titles = {**_TITLES, "loop": loop_title}
    print(title)
    for table in tables:
        print(f"\n{titles[table.case]}")
        print(format_modal_table(table, chars[table.case]))
    print(f"\nsampled loop spectral radius: {analysis.loop_spectral_radius:.6f}")
    data = {**header, **analysis.to_dict()}
    for case, char in chars.items():
        for i, row in enumerate(data[case]["modes"]):
            row["character"] = char.to_dict(i)
    return data


def _arm(arm, args) -> dict:
    from flexarm.control.outputs.mode_table import format_modal_table
    from flexarm.modes import mode_character

    fm = arm.model(args.model, args.segments)
    locked, q = arm.locked_modes(fm)
    tables = (locked, arm.free_modes(fm)[0]) if arm.joints else (locked,)
    models = ", ".join(sorted({s.model for s in fm.links})) or "no flexible link"
    print(f"{arm.label}, {models} model: natural modes at the static equilibrium of the posture")
    posture = ", ".join(f"{k} = {v:.4f}" for k, v in arm.posture)
    posture = posture or "the URDF's neutral configuration"
    print(f"  {arm.posture_name} [rad or m]: {posture}")
    data = {"system": str(arm.urdf), "model": args.model, "segments": args.segments}
    data["posture"] = dict(arm.posture)
    for table in tables:
        char = mode_character(fm, table.shapes, q)
        print(f"\n{_TITLES[table.case]}")
        print(format_modal_table(table, char))
        data[table.case] = table.to_dict()
        for i, row in enumerate(data[table.case]["modes"]):
            row["character"] = char.to_dict(i)
    return data


def handle(args) -> int:
    import json

    from flexarm.input_checks import check_output_file

    if args.json is not None:
        check_output_file("--json", args.json)
    named = named_arms(args)
    data = _arm(named.arm, args) if named.kind == "arm" else _pair(named, args)
    if args.json is not None:
        Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
