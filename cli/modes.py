"""The ADAM pair's modal table at rest (``flexarm modes``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from flexarm.cli.common import add_model_options
from flexarm.cli.help_text import MODES_DESCRIPTION

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "modes"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``modes`` subcommand's options."""
    p = sub.add_parser(
        "modes",
        help="print the ADAM pair's modal table at rest (locked / servo / sampled loop)",
        description=MODES_DESCRIPTION,
    )
    add_model_options(p, "paper")
    p.add_argument(
        "--json", metavar="FILE", help="also write the table as JSON (default: not written)"
    )
    return p


def handle(args) -> int:
    import json

    from flexarm.adam.system import adam_system
    from flexarm.control.scenario.linear_loop import modal_analysis
    from flexarm.input_checks import check_output_file
    from flexarm.modes import mode_character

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
