"""The report of a calibration: as text (what ``flexarm identify`` prints) and as JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..input_checks import check_output_file
from .calibrate import Identification
from .fit import IDENTIFIABLE

__all__ = ["format_report", "report_dict", "write_report"]


def format_report(result: Identification, title: str = "") -> str:
    """The report as lines of text: parameters, correlations, identifiability, modes, notes."""
    n_modes = len(result.modes)
    postures = len({m.posture for m in result.modes})
    lines = [
        f"{title or 'calibration'}: link model {result.model}, {n_modes} measured modes at "
        f"{postures} posture(s), {len(result.parameters)} free parameter(s)",
        "parameters (nominal -> identified +- standard error):",
    ]
    width = max(len(p.name) for p in result.parameters)
    for p in result.parameters:
        if not p.fitted:
            lines.append(
                f"  {p.name:{width}s}  {p.nominal:.6g} {p.unit}: unidentifiable, left nominal"
            )
            continue
        change = f"{100 * (p.value / p.nominal - 1):+.2f} %" if p.nominal else "nominal 0"
        lines.append(
            f"  {p.name:{width}s}  {p.nominal:.6g} -> {p.value:.6g} +- {p.std_error:.3g} {p.unit}"
            f"  ({change})"
        )
    lines += _correlations(result, width)
    sv = ", ".join(f"{s:.3g}" for s in result.singular_values)
    lines.append(f"identifiability: singular values {sv} (seen: >= {IDENTIFIABLE:g})")
    lines += [f"  the data cannot separate: {c}" for c in result.unseen] or [
        "  every direction of the free parameters is seen"
    ]
    lines += _mode_lines(result)
    lines += [f"note: {w}" for w in result.warnings]
    status = "converged" if result.converged else "NOT converged (the iteration limit)"
    lines.append(f"fit: {status}, {result.evaluations} model evaluations, {result.seconds:.1f} s")
    return "\n".join(lines)


def _correlations(result: Identification, width: int) -> list[str]:
    names = [p.name for p in result.parameters if p.fitted]
    idx = [i for i, p in enumerate(result.parameters) if p.fitted]
    if len(idx) < 2:
        return []
    C = result.correlation[np.ix_(idx, idx)]
    head = "  " + " " * width + "".join(f" {k + 1:>6d}" for k in range(len(idx)))
    rows = [
        f"  {n:{width}s}" + "".join(f" {c:+6.2f}" for c in row) + f"   ({i + 1})"
        for i, (n, row) in enumerate(zip(names, C, strict=True))
    ]
    return ["correlations:", head, *rows]


def _mode_lines(result: Identification) -> list[str]:
    lines = [
        "modes (measured against the nominal and the calibrated model):",
        "  posture          #  measured [Hz]   nominal [Hz]    err   calibrated [Hz]    err  "
        "paired by   model mode",
    ]
    for m in result.modes:
        used = "" if m.used else "  (dropped: beyond the model)"
        lines.append(
            f"  {m.posture[:15]:15s} {m.index:2d}  {m.measured:13.4f}  {m.nominal:13.4f} "
            f"{_pct(m.nominal, m.measured)}  {m.calibrated:16.4f} {_pct(m.calibrated, m.measured)}  "
            f"{m.paired_by:10s}  {m.kind} {m.order}{used}"
        )
        if not math.isnan(m.measured_damping):
            lines.append(
                f"  {'':15s}     damping ratio {m.measured_damping:.4f}: nominal "
                f"{m.nominal_damping:.4f}, calibrated {m.calibrated_damping:.4f}"
            )
    return lines


def _pct(value: float, ref: float) -> str:
    return f"{100 * (value / ref - 1):+6.2f}%"


def report_dict(result: Identification) -> dict:
    """The report as JSON-ready data (every number in SI units)."""
    return {
        "model": result.model,
        "parameters": [p._asdict() for p in result.parameters],
        "correlation": result.correlation.tolist(),
        "singular_values": result.singular_values.tolist(),
        "unidentifiable_combinations": list(result.unseen),
        "modes": [
            {
                k: (None if isinstance(v, float) and math.isnan(v) else v)
                for k, v in m._asdict().items()
            }
            for m in result.modes
        ],
        "warnings": list(result.warnings),
        "evaluations": result.evaluations,
        "seconds": result.seconds,
        "converged": result.converged,
    }


def write_report(result: Identification, path) -> Path:
    """Write :func:`report_dict` as JSON to ``path``."""
    target = check_output_file("--json", path)
    target.write_text(json.dumps(report_dict(result), indent=2) + "\n")
    return target
