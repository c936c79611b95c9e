"""Build, then solve: the calibration problem of one arm against its measured modes.

:func:`build_problem` pairs the measured modes with the nominal model's
(:mod:`flexarm.identify.pairing`), weights each residual by what the
measurement and the link model can resolve (:mod:`flexarm.identify.accuracy`)
and returns an inspectable :class:`Problem`; :mod:`flexarm.identify.fit` solves it.

Residuals, one per kept measurement, in units of their expected error:

.. math::

    r_f = \\frac{\\ln(f_{model}/f_{meas})}{\\sqrt{\\sigma_f^2 + a^2}}, \\qquad
    r_\\zeta = \\frac{\\zeta_{model} - \\zeta_{meas}}{\\sigma_{\\zeta,rel}\\,\\zeta_{meas}
    + \\sigma_{\\zeta,abs}}

with :math:`\\sigma_f` the frequency noise (default :data:`FREQUENCY_NOISE`), :math:`a`
the link model's accuracy on the paired mode, and the damping ratio's noise
:data:`DAMPING_NOISE_REL` of it plus :data:`DAMPING_NOISE_ABS` (a damping ratio is
measured far less precisely than a frequency). The unknowns are the free
parameters in their scales, :math:`x_j = p_j/s_j`.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np

from ..exceptions import FlexarmWarning, InvalidInputError
from .accuracy import DROP_ACCURACY, mode_accuracy
from .arm_model import ArmModel, PostureModes
from .measured import MeasuredModes, check_postures
from .pairing import Pairing, pair_modes

__all__ = [
    "DAMPING_NOISE_ABS",
    "DAMPING_NOISE_REL",
    "FREQUENCY_NOISE",
    "Problem",
    "Weights",
    "build_problem",
]

#: Relative noise of a measured frequency, the default [-] (a tap test resolves 0.5 %).
FREQUENCY_NOISE = 0.005
#: Relative and absolute noise of a measured damping ratio [-].
DAMPING_NOISE_REL = 0.10
DAMPING_NOISE_ABS = 2e-4


class Weights(NamedTuple):
    """How each measured mode of one posture enters the fit.

    Attributes:
        frequency: Divisor of the frequency residual, :math:`\\sqrt{\\sigma_f^2 + a^2}`
            (``inf``: dropped) ``(m,)`` [-].
        damping: Divisor of the damping residual (``inf``: none measured) ``(m,)`` [-].
        accuracy: The link model's accuracy :math:`a` on the paired mode ``(m,)`` [-].
    """

    frequency: np.ndarray
    damping: np.ndarray
    accuracy: np.ndarray


class Problem(NamedTuple):
    """A calibration problem, built (:func:`build_problem`), not yet solved.

    Attributes:
        arm: The arm and its free parameters (:class:`~flexarm.identify.arm_model.ArmModel`).
        measured: The measured modes.
        pairings: One :class:`~flexarm.identify.pairing.Pairing` per posture, at the
            nominal values (the residuals pair again at every evaluation).
        weights: One :class:`Weights` per posture.
        nominal_modes: The nominal model's modes per posture.
        n_modes: Modes computed per posture.
        warnings: What the building noticed (modes beyond the model, dropped).
        model: The link model's name (with ``+torsion``), for the report.
    """

    arm: ArmModel
    measured: MeasuredModes
    pairings: tuple[Pairing, ...]
    weights: tuple[Weights, ...]
    nominal_modes: tuple[PostureModes, ...]
    n_modes: int
    warnings: tuple[str, ...]
    model: str

    @property
    def free(self):
        """The free parameters (the arm's)."""
        return self.arm.free

    @property
    def nominal(self) -> np.ndarray:
        """Their nominal values [their units]."""
        return self.arm.nominal

    @property
    def scales(self) -> np.ndarray:
        """:math:`s_j` of each free parameter [its unit]."""
        return np.array([p.scale for p in self.arm.free])

    @property
    def n_residuals(self) -> int:
        """How many measurements take part (dropped modes excluded)."""
        return int(sum(np.isfinite(w.frequency).sum() + np.isfinite(w.damping).sum()
                       for w in self.weights))  # fmt: skip

    def evaluate(self, values) -> tuple[PostureModes, ...]:
        """The model's modes at every posture with the free parameters at ``values``."""
        return tuple(self.arm.modes(values, p.joints, self.n_modes) for p in self.measured.postures)

    def residuals(self, values) -> np.ndarray:
        """The weighted residuals at ``values`` [their units] (module docstring).

        The pairing is remade at every evaluation, by the same rule: a mode of the
        model that crosses another of a different character keeps its pair.
        """
        out = []
        for i, (post, w, modes) in enumerate(
            zip(self.measured.postures, self.weights, self.evaluate(values), strict=True)
        ):
            index = pair_modes(post, modes, f"posture[{i}]", strict=False).model_index
            f, z = modes.frequencies[index], modes.damping[index]
            meas_f = np.array([m.frequency for m in post.modes])
            meas_z = np.array([np.nan if m.damping is None else m.damping for m in post.modes])
            keep = np.isfinite(w.frequency)
            out.append(np.log(f[keep] / meas_f[keep]) / w.frequency[keep])
            has = np.isfinite(w.damping)
            out.append((z[has] - meas_z[has]) / w.damping[has])
        return np.concatenate(out)


def build_problem(
    arm: ArmModel,
    measured: MeasuredModes,
    model: str,
    segments: int,
    torsion: bool,
    frequency_noise: float = FREQUENCY_NOISE,
) -> Problem:
    """The calibration problem (module docstring).

    Args:
        arm: The arm built at its nominal values with the free parameters.
        measured: The measured modes.
        model: The link model of the arm's links (its accuracy table).
        segments: Their segments (``precise``).
        torsion: Whether the lumped links have their twist coordinate.
        frequency_noise: :math:`\\sigma_f` [-], > 0.

    Raises:
        InvalidInputError: a posture naming a joint the arm lacks, a measured mode
            the model cannot pair, or fewer measurements than free parameters.
    """
    fm = arm.fmodel
    joints = [fm.model.names[j] for j in range(1, fm.model.njoints)
              if fm.model.joints[j].idx_v in set(int(i) for i in fm.theta_idx_v)]  # fmt: skip
    check_postures(measured, joints)
    most = max(len(p.modes) for p in measured.postures)
    n_modes = min(fm.n_e, 2 * most + 6)
    nominal = tuple(arm.modes(arm.nominal, p.joints, n_modes) for p in measured.postures)
    pairings, weights, notes = [], [], []
    label = f"{model}+torsion" if torsion and model != "precise" else model
    for i, (post, modes) in enumerate(zip(measured.postures, nominal, strict=True)):
        pairing = pair_modes(post, modes, f"posture[{i}]")
        w, why = _weights(post, modes, pairing, (model, segments, torsion), frequency_noise)
        pairings.append(pairing)
        weights.append(w)
        notes += [f"posture {post.name!r}: {text}" for text in why]
    for note in notes:
        warnings.warn(note, FlexarmWarning, stacklevel=2)
    problem = Problem(arm, measured, tuple(pairings), tuple(weights), nominal, n_modes,
                      tuple(notes), label)  # fmt: skip
    if problem.n_residuals < len(arm.free):
        raise InvalidInputError(
            "measured",
            f"{problem.n_residuals} measurements",
            f"at least as many measurements as free parameters ({len(arm.free)})",
            "measure more modes or postures, or free fewer parameters",
        )
    return problem


def _weights(post, modes: PostureModes, pairing: Pairing, link_model, noise: float):
    """The :class:`Weights` of one posture and the notes on modes beyond the model."""
    m = len(post.modes)
    freq, damp, acc = np.empty(m), np.full(m, np.inf), np.empty(m)
    notes = []
    for i, (mode, j) in enumerate(zip(post.modes, pairing.model_index, strict=True)):
        kind, order = modes.kinds[j], int(modes.order[j])
        a = mode_accuracy(*link_model, kind, order)
        acc[i] = a
        freq[i] = np.hypot(noise, a) if a <= DROP_ACCURACY else np.inf
        if a > DROP_ACCURACY:
            notes.append(
                f"measured mode {i + 1} ({mode.frequency:g} Hz, paired with the model's "
                f"{kind} mode {order}) lies beyond the {link_model[0]!r} model's accuracy "
                f"({_percent(a)}): dropped from the fit (a finer link model represents it)"
            )
        elif a > noise:
            notes.append(
                f"measured mode {i + 1} ({mode.frequency:g} Hz, {kind} {order}): the "
                f"{link_model[0]!r} model is accurate to {_percent(a)} there, more than the "
                f"measurement's {_percent(noise)}: weighted down"
            )
        if mode.damping is not None:
            damp[i] = DAMPING_NOISE_REL * mode.damping + DAMPING_NOISE_ABS
    return Weights(freq, damp, acc), notes


def _percent(a: float) -> str:
    return "no such mode" if not np.isfinite(a) else f"{100 * a:.2g} %"
