"""Calibrate a pair's links to a measured run: :func:`identify_run` (``flexarm identify CONFIG``).

The same fit as :func:`flexarm.identify.identify`, from a time series: a pair
configuration (as ``flexarm run`` takes) and a CSV of measured columns named as
flexarm writes them (``run.csv``: the object pose, the internal force and
moment, the tip deflections, ...). Each evaluation changes the free parameters
of the links named (``link3.EI`` changes ``link3`` on every arm that has it),
builds the pair and simulates the configuration's task for the measured span
(:func:`flexarm.control.config.pair.run_pair`, the compiled kernel where it
runs), and compares every measured column flexarm also writes, interpolated at
the measured times:

.. math::

    r_{c,k} = \\frac{y_c^{sim}(t_k) - y_c^{meas}(t_k)}{\\sigma_c}, \\qquad
    \\sigma_c = \\texttt{noise}\\cdot\\mathrm{rms}_k(y_c^{meas} - \\bar y_c^{meas})

(each column in units of its own variation, so a force and a deflection weigh
alike). Identifiability, the bounded fit and the standard errors are
:func:`flexarm.identify.fit.solve`'s.

**Cost.** One evaluation is one build and one run; a fit takes
:math:`(4n + 1)` evaluations for its two Jacobians plus :math:`2n + 1` per
iteration (central differences), i.e. linear in the number of free parameters
:math:`n` and in the simulated span (the run's cost). The ADAM pair's 2 s run
costs about 0.2 s, so a two-parameter fit about 15 s (benchmarks/bench_identify.py).
"""

from __future__ import annotations

import csv
import dataclasses
import time
from typing import NamedTuple

import numpy as np

from flexarm.control.config.loader import PairConfig, load_config
from flexarm.exceptions import InvalidInputError
from flexarm.identify.fit import IDENTIFIABLE, solve
from flexarm.identify.parameters import FreeParameter, apply_parameters, parse_free
from flexarm.input_checks import check_positive, read_text_file

__all__ = [
    "RunFit",
    "format_run_fit",
    "identify_run",
    "read_measured_run",
    "run_columns_of",
    "run_fit_dict",
]

#: The measured columns' noise, the default, relative to each column's variation [-].
RUN_NOISE = 0.02


class RunFit(NamedTuple):
    """A pair calibrated to a measured run.

    Attributes:
        parameters: ``(name, unit, nominal, value, std_error, fitted)`` per parameter
            (:class:`flexarm.identify.ParameterRow`).
        correlation: Their correlations ``(n, n)``.
        singular_values: Of the nominal Jacobian (identifiability).
        unseen: The combinations the run cannot separate.
        columns: The columns compared.
        rms_nominal: Each column's RMS error of the nominal model [its unit].
        rms_calibrated: The same of the calibrated model.
        specs: The calibrated links of each arm.
        evaluations: Runs simulated.
        seconds: Wall time [s].
        converged: Whether the solver met its tolerance.
    """

    parameters: tuple
    correlation: np.ndarray
    singular_values: np.ndarray
    unseen: tuple[str, ...]
    columns: tuple[str, ...]
    rms_nominal: np.ndarray
    rms_calibrated: np.ndarray
    specs: tuple[tuple, tuple]
    evaluations: int
    seconds: float
    converged: bool


def read_measured_run(path) -> dict[str, np.ndarray]:
    """A CSV of measured columns (a header of names, then numbers), ``{name: (n,)}``.

    Raises:
        InvalidInputError: unreadable file, no ``t`` column, a row of the wrong
            length, a value that is not a finite number, times not increasing.
    """
    text = read_text_file("measured", path, "a CSV of measured columns")
    rows = list(csv.reader(text.splitlines()))
    if not rows or "t" not in rows[0]:
        raise InvalidInputError("measured", str(path), "a CSV whose header names a column t [s]")
    head, body = rows[0], [r for r in rows[1:] if r]
    try:
        data = np.array([[float(x) for x in r] for r in body if len(r) == len(head)])
    except ValueError as exc:
        raise InvalidInputError(
            "measured", str(path), "numbers under the header", str(exc)
        ) from exc
    if len(data) != len(body) or len(data) < 2 or not np.all(np.isfinite(data)):
        raise InvalidInputError("measured", str(path), "two or more full rows of finite numbers")
    out = {name: data[:, i] for i, name in enumerate(head)}
    if np.any(np.diff(out["t"]) <= 0):
        raise InvalidInputError("measured.t", str(path), "increasing times [s]")
    return out


def run_columns_of(pair, result) -> dict[str, np.ndarray]:
    """A run's columns by name, as its ``run.csv`` holds them."""
    if pair.config.layout == "paper":
        from flexarm.control.scenario.result import CSV_COLUMNS

        base = getattr(result, "base", result)
        return {c: base.report[:, i] for i, c in enumerate(CSV_COLUMNS)}
    from flexarm.control.outputs.run_files import run_columns, run_table

    table = run_table(pair.system, result)
    return {c: table[:, i] for i, c in enumerate(run_columns(pair.system, result))}


class _RunProblem:
    """The run-fit problem in the form :func:`flexarm.identify.fit.solve` takes."""

    def __init__(self, config: PairConfig, measured, free, noise: float):
        self.config, self.measured, self.free = config, measured, tuple(free)
        self.nominal = np.array([p.nominal for p in free])
        self.scales = np.array([p.scale for p in free])
        self.evaluations = 0
        sim = self.simulate(self.nominal)
        self.columns = tuple(c for c in measured if c != "t" and c in sim)
        if not self.columns:
            raise InvalidInputError(
                "measured", sorted(measured), f"columns flexarm writes (some of {sorted(sim)})"
            )
        var = [np.sqrt(np.mean((measured[c] - measured[c].mean()) ** 2)) for c in self.columns]
        self.sigma = noise * np.maximum(np.array(var), 1e-12)

    def specs_at(self, values) -> PairConfig:
        arms = []
        for arm in self.config.arms:
            own = [p for p in self.free if p.owner in {s.link for s in arm.links}]
            vals = [v for p, v in zip(self.free, values, strict=True) if p in own]
            links, _ = apply_parameters(arm.links, None, own, vals) if own else (arm.links, None)
            arms.append(dataclasses.replace(arm, links=tuple(links)))
        return dataclasses.replace(self.config, arms=tuple(arms))

    def simulate(self, values) -> dict[str, np.ndarray]:
        from flexarm.control.config.pair import run_pair

        self.evaluations += 1
        span = float(self.measured["t"][-1])
        out = run_pair(self.specs_at(values), None, duration=span)
        cols = run_columns_of(out.pair, out.result)
        t = cols["t"]
        return {c: np.interp(self.measured["t"], t, y) for c, y in cols.items()}

    def residuals(self, values) -> np.ndarray:
        sim = self.simulate(values)
        r = [(sim[c] - self.measured[c]) / s for c, s in zip(self.columns, self.sigma, strict=True)]
        return np.concatenate(r)

    def rms(self, values) -> np.ndarray:
        sim = self.simulate(values)
        return np.array([np.sqrt(np.mean((sim[c] - self.measured[c]) ** 2)) for c in self.columns])


def identify_run(
    config, measured, free, noise: float = RUN_NOISE, threshold: float = IDENTIFIABLE
) -> RunFit:
    """Calibrate ``config``'s links to a measured run (module docstring).

    Args:
        config: A pair configuration (a :class:`PairConfig` or its file).
        measured: The measured columns (``{name: values}`` with ``t`` [s]) or a CSV file.
        free: The free parameters: ``<link>.EI``, ``<link>.GJ``, ``<link>.damping_ratio``.
        noise: The columns' noise relative to their variation [-].
        threshold: Identifiability threshold (:data:`flexarm.identify.fit.IDENTIFIABLE`).

    Raises:
        InvalidInputError: a bad file, parameter, or no column in common.
    """
    from flexarm.identify.calibrate import ParameterRow

    start = time.perf_counter()
    config = config if isinstance(config, PairConfig) else load_config(config)
    data = measured if isinstance(measured, dict) else read_measured_run(measured)
    links = [s for arm in config.arms for s in arm.links]
    unique = list({s.link: s for s in links}.values())
    params: tuple[FreeParameter, ...] = parse_free(free, unique, None, 1.0)
    problem = _RunProblem(config, data, params, check_positive("noise", noise))
    sol = solve(problem, threshold)
    rows = tuple(
        ParameterRow(p.name, p.unit, p.nominal, float(v), float(e), bool(f))
        for p, v, e, f in zip(params, sol.values, sol.std_errors, sol.identifiability.fitted,
                              strict=True)
    )  # fmt: skip
    specs = tuple(arm.links for arm in problem.specs_at(sol.values).arms)
    return RunFit(
        rows, sol.correlation, sol.identifiability.singular_values, sol.identifiability.unseen,
        problem.columns, problem.rms(problem.nominal), problem.rms(sol.values), specs,
        problem.evaluations, time.perf_counter() - start, sol.converged,
    )  # fmt: skip


def format_run_fit(fit: RunFit, title: str = "") -> str:
    """The report of a run fit as text (the parameters, identifiability, each column's error)."""
    lines = [f"{title or 'run fit'}: {len(fit.columns)} measured columns, "
             f"{len(fit.parameters)} free parameter(s)",
             "parameters (nominal -> identified +- standard error):"]  # fmt: skip
    for p in fit.parameters:
        if not p.fitted:
            lines.append(f"  {p.name}  {p.nominal:.6g} {p.unit}: unidentifiable, left nominal")
        else:
            lines.append(
                f"  {p.name}  {p.nominal:.6g} -> {p.value:.6g} +- {p.std_error:.3g} {p.unit}"
            )
    sv = ", ".join(f"{s:.3g}" for s in fit.singular_values)
    lines.append(f"identifiability: singular values {sv} (seen: >= {IDENTIFIABLE:g})")
    lines += [f"  the run cannot separate: {c}" for c in fit.unseen]
    lines.append("columns (RMS error, nominal -> calibrated, in the column's unit):")
    for c, a, b in zip(fit.columns, fit.rms_nominal, fit.rms_calibrated, strict=True):
        lines.append(f"  {c:24s} {a:.4g} -> {b:.4g}")
    status = "converged" if fit.converged else "NOT converged (the iteration limit)"
    lines.append(f"fit: {status}, {fit.evaluations} runs simulated, {fit.seconds:.1f} s")
    return "\n".join(lines)


def run_fit_dict(fit: RunFit) -> dict:
    """The run fit as JSON-ready data."""
    return {
        "parameters": [p._asdict() for p in fit.parameters],
        "correlation": fit.correlation.tolist(),
        "singular_values": fit.singular_values.tolist(),
        "unidentifiable_combinations": list(fit.unseen),
        "columns": list(fit.columns),
        "rms_nominal": fit.rms_nominal.tolist(),
        "rms_calibrated": fit.rms_calibrated.tolist(),
        "evaluations": fit.evaluations,
        "seconds": fit.seconds,
        "converged": fit.converged,
    }
