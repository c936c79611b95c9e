"""Calibrate an arm's model to its measured modes: :func:`identify` (``flexarm identify``).

Build the arm with its nominal spec in the chosen link model (``precise`` by
default), pair and weight the measurements (:mod:`flexarm.identify.problem`),
find what the data can see and fit it (:mod:`flexarm.identify.fit`), and return
an :class:`Identification`: each free parameter's nominal and identified value
with its standard error and correlations, the identifiability, each measured
mode against the nominal and the calibrated model, and the calibrated spec
(:func:`flexarm.identify.spec_file.write_spec` writes it).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from ..exceptions import InvalidInputError
from ..input_checks import check_integer, check_positive
from ..payload import Payload
from ..sizes import MAX_SEGMENTS
from ..spec import LINK_MODELS, TORSION_MODELS, FlexibleLinkSpec
from .arm_model import ArmModel
from .fit import IDENTIFIABLE, Solution, solve
from .measured import MeasuredModes
from .pairing import pair_modes
from .parameters import FreeParameter, apply_joint_parameters, apply_parameters, parse_free
from .problem import FREQUENCY_NOISE, Problem, build_problem

__all__ = ["Identification", "ModeRow", "ParameterRow", "identify"]


class ParameterRow(NamedTuple):
    """One free parameter's result.

    Attributes:
        name: As given (``link3.EI``).
        unit: Its unit.
        nominal: The spec's value.
        value: The identified value (the nominal one if the data cannot see it).
        std_error: Its standard error (0 if not fitted).
        fitted: Whether it was fitted (else: unidentifiable, left nominal).
    """

    name: str
    unit: str
    nominal: float
    value: float
    std_error: float
    fitted: bool


class ModeRow(NamedTuple):
    """One measured mode against the nominal and the calibrated model.

    Attributes:
        posture: The posture's name.
        index: The mode's rank among the posture's measured modes (1: first).
        measured: Measured frequency [Hz].
        nominal: The paired nominal-model frequency [Hz].
        calibrated: The paired calibrated-model frequency [Hz].
        measured_damping: Measured damping ratio [-] (NaN: not measured).
        nominal_damping: The nominal model's [-].
        calibrated_damping: The calibrated model's [-].
        kind: The paired model mode's character.
        order: Its rank among the model modes of that character.
        paired_by: ``"character"`` or ``"order"``.
        accuracy: The link model's accuracy on it [-].
        used: Whether its frequency took part in the fit (else dropped).
    """

    posture: str
    index: int
    measured: float
    nominal: float
    calibrated: float
    measured_damping: float
    nominal_damping: float
    calibrated_damping: float
    kind: str
    order: int
    paired_by: str
    accuracy: float
    used: bool


class Identification(NamedTuple):
    """A calibration's result (module docstring).

    Attributes:
        parameters: One row per free parameter.
        correlation: Correlations of the parameters ``(n, n)``.
        singular_values: Of the nominal Jacobian (identifiability) ``(n,)`` [-].
        unseen: The combinations the data cannot separate.
        modes: One row per measured mode.
        specs: The calibrated links.
        payload: The calibrated payload (``None``: none).
        joints: The calibrated flexible joints.
        model: The link model (``precise``, ``beam2+torsion``, ...).
        warnings: What the calibration noticed.
        evaluations: Model evaluations.
        seconds: Wall time [s].
        converged: Whether the solver met its tolerance.
    """

    parameters: tuple[ParameterRow, ...]
    correlation: np.ndarray
    singular_values: np.ndarray
    unseen: tuple[str, ...]
    modes: tuple[ModeRow, ...]
    specs: tuple[FlexibleLinkSpec, ...]
    payload: Payload | None
    joints: tuple
    model: str
    warnings: tuple[str, ...]
    evaluations: int
    seconds: float
    converged: bool


def identify(
    urdf,
    specs: Sequence[FlexibleLinkSpec],
    measured: MeasuredModes,
    free,
    payload: Payload | None = None,
    model: str | None = "precise",
    segments: int | None = None,
    torsion: bool | None = None,
    frequency_noise: float = FREQUENCY_NOISE,
    armature: Mapping[str, float] | None = None,
    gravity=None,
    threshold: float = IDENTIFIABLE,
    joints: Sequence = (),
) -> Identification:
    """Calibrate the arm of ``urdf`` + ``specs`` to ``measured`` (module docstring).

    Args:
        urdf: The rigid arm's URDF (path or text).
        specs: Its flexible links, nominal.
        measured: The measured modes (:func:`~flexarm.identify.measured.load_measured`).
        free: The free parameters' names (:mod:`flexarm.identify.parameters`).
        payload: A payload the URDF leaves out (its nominal mass), or ``None``.
        model: Link model of every link (``None``: the specs' own).
        segments: Segments of the ``precise`` model (``None``: the specs' own).
        torsion: Twist coordinates of the lumped models (``None``: the specs' own).
        frequency_noise: Relative noise of a measured frequency [-].
        armature: Reflected rotor inertias per joint [kg m^2].
        gravity: World gravity [m/s^2].
        threshold: Identifiability threshold (:data:`~flexarm.identify.fit.IDENTIFIABLE`).
        joints: The arm's flexible joints (:class:`~flexarm.joint_spec.FlexibleJointSpec`),
            nominal: their ``<joint>.stiffness`` and ``.damping`` may be free.

    Raises:
        InvalidInputError: a bad name, posture, pairing, too few measurements.
    """
    start = time.perf_counter()
    specs = _with_model(specs, model, segments, torsion)
    if not isinstance(measured, MeasuredModes):
        raise InvalidInputError("measured", measured, "MeasuredModes (load_measured)")
    noise = check_positive("frequency_noise", frequency_noise, high=1.0)
    arm = ArmModel(urdf, specs, (), payload, armature, gravity, joints)
    params = parse_free(free, specs, payload, arm.fmodel.total_mass, joints)
    arm.set_free(params)
    s = specs[0]
    problem = build_problem(arm, measured, s.model, s.segments, s.twists, noise)
    solution = solve(problem, threshold)
    return _identification(params, problem, solution, (specs, payload, joints), start)


def _identification(params, problem, solution, nominal, start: float) -> Identification:
    """The :class:`Identification` of a solved problem; ``nominal`` = (specs, payload, joints)."""
    specs, payload, joints = nominal
    calibrated, cal_payload = apply_parameters(specs, payload, params, solution.values)
    cal_joints = apply_joint_parameters(joints, params, solution.values)
    return Identification(
        _parameter_rows(params, solution),
        solution.correlation,
        solution.identifiability.singular_values,
        solution.identifiability.unseen,
        _mode_rows(problem, solution),
        tuple(calibrated),
        cal_payload,
        tuple(cal_joints),
        problem.model,
        problem.warnings + _unseen_notes(params, solution),
        solution.evaluations,
        time.perf_counter() - start,
        solution.converged,
    )


def _with_model(specs, model, segments, torsion) -> list[FlexibleLinkSpec]:
    """The specs with the link model, segments and torsion asked for."""
    specs = list(specs)
    if not specs or not all(isinstance(s, FlexibleLinkSpec) for s in specs):
        raise InvalidInputError("specs", specs, "one or more FlexibleLinkSpec")
    if model is not None and model not in LINK_MODELS:
        raise InvalidInputError("model", model, f"one of {', '.join(LINK_MODELS)}")
    change = {}
    if model is not None:
        change["model"] = model
    if segments is not None:
        change["segments"] = check_integer("segments", segments, 1, MAX_SEGMENTS)
    if torsion is not None:
        change["torsion"] = bool(torsion) and (model or specs[0].model) in TORSION_MODELS
    return [dataclasses.replace(s, **change) for s in specs]


def _parameter_rows(params: Sequence[FreeParameter], sol: Solution) -> tuple[ParameterRow, ...]:
    fitted = sol.identifiability.fitted
    return tuple(
        ParameterRow(p.name, p.unit, p.nominal, float(v), float(e), bool(f))
        for p, v, e, f in zip(params, sol.values, sol.std_errors, fitted, strict=True)
    )


def _mode_rows(problem: Problem, sol: Solution) -> tuple[ModeRow, ...]:
    """Each measured mode against the nominal model's pair and the calibrated model's."""
    calibrated = problem.evaluate(sol.values)
    rows = []
    for k, (post, pairing, w, nom, cal) in enumerate(zip(
        problem.measured.postures, problem.pairings, problem.weights,
        problem.nominal_modes, calibrated, strict=True,
    )):  # fmt: skip
        now = pair_modes(post, cal, f"posture[{k}]", strict=False)
        for i, mode in enumerate(post.modes):
            j, c = pairing.model_index[i], now.model_index[i]
            rows.append(ModeRow(
                post.name, i + 1, mode.frequency, float(nom.frequencies[j]),
                float(cal.frequencies[c]), math.nan if mode.damping is None else mode.damping,
                float(nom.damping[j]), float(cal.damping[c]), cal.kinds[c], int(cal.order[c]),
                "character" if now.by_character[i] else "order", float(w.accuracy[i]),
                bool(np.isfinite(w.frequency[i])),
            ))  # fmt: skip
    return tuple(rows)


def _unseen_notes(params, sol: Solution) -> tuple[str, ...]:
    left = [p.name for p, f in zip(params, sol.identifiability.fitted, strict=True) if not f]
    if not left:
        return ()
    return (
        f"unidentifiable from these measurements, left at the nominal value: {', '.join(left)}",
    )
