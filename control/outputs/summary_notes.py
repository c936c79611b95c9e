"""The summary's explanations: what a number shows and why it is what it is.

The parts of :func:`flexarm.control.outputs.summary.summarize` that say more
than a value:

* :func:`tip_peaks`: the peak tip deflection of each flexible link **per
  bending axis** (the summary once gave the norm of both, gravity's constant
  sag included, where Fig. 8 plots the first axis only: 2.108 mm against a
  panel peaking at 0.32 mm), named as the CSV names it (``delta_y13``) on an
  ADAM-like pair, else ``<link> <axis>``;
* :func:`paper_fraction`: the paper's law settles, by design, at
  :math:`K_{hp}/(1 + K_{hp})` of the force and moment asked (2.857 N of 10 N
  at :math:`K_{hp} = 0.4`: the velocity servo needs an error to hold a torque);
* :func:`wrench_excursions`: the largest excursion of the internal force and
  of the moment over the run, beyond a target (its overshoot) or away from 0
  where none is asked (a 1 N m moment spike at :math:`t = 0.01` s that the
  last second's mean hides; the squeeze's rise from 0 to its target is not one);
* :func:`limit_note`: why a pose error remains, when a joint ends at its
  position limit (the target needs it past the limit).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LIMIT_NEAR",
    "POSE_ERROR_NOTE",
    "limit_note",
    "paper_fraction",
    "tip_peaks",
    "wrench_excursions",
]

#: Distance from a position limit at which a joint counts as at it [rad or m]
#: (the QP law's default margin 0.05 plus one part in five).
LIMIT_NEAR = 0.06
#: Pose error above which the summary looks for a joint at its limit [m].
POSE_ERROR_NOTE = 1e-3
#: The ADAM pair's deflection columns of the CSV (report columns 7-14).
_ADAM_COLUMNS = (
    "delta_y13", "delta_z13", "delta_y15", "delta_z15",
    "delta_y23", "delta_z23", "delta_y25", "delta_z25",
)  # fmt: skip
_WRENCH = ("F_rx", "F_ry", "F_rz", "N_rx", "N_ry", "N_rz")


def tip_peaks(fmodel, tips: np.ndarray) -> tuple[tuple[str, float], ...]:
    """``(name, peak |deflection| [m])`` per link and bending axis, in report order.

    Args:
        fmodel: The pair's :class:`~flexarm.model.FlexibleModel`.
        tips: The run's tip deflections ``(N, 2 n_links)`` [m] (two per link).
    """
    peaks = np.max(np.abs(tips), axis=0, initial=0.0)
    if len(fmodel.links) == 4 and tips.shape[1] == len(_ADAM_COLUMNS):
        names = _ADAM_COLUMNS
    else:
        names = tuple(f"{s.link} {a}" for s in fmodel.links for a in s.axes)
    return tuple((n, float(p)) for n, p in zip(names, peaks, strict=True))


def paper_fraction(law: str, experiment) -> float | None:
    """:math:`K_{hp}/(1 + K_{hp})`, what the paper's law reaches of a target (else ``None``)."""
    if law != "paper":
        return None
    k = float(experiment.K_hp)
    return k / (1.0 + k)


def wrench_excursions(t, h_internal, target) -> tuple:
    """Largest excursion of the internal force and of the moment: ``(name, value, t)`` each.

    A component asked to be 0 counts its ``|h|``, one with a target its
    overshoot ``max(0, sign(h_d) h - |h_d|)``.

    Args:
        t: Sample times ``(N,)`` [s].
        h_internal: The internal wrench ``(N, 6)`` [N, N m].
        target: Its target ``(6,)``.
    """
    h, h_d = np.asarray(h_internal), np.asarray(target, dtype=float)
    sign = np.sign(h_d)
    dev = np.where(sign == 0.0, np.abs(h), np.maximum(0.0, sign * h - np.abs(h_d)))
    out = []
    for cols in (slice(0, 3), slice(3, 6)):
        block = dev[:, cols]
        k, c = np.unravel_index(int(np.argmax(block)), block.shape)
        out.append((_WRENCH[cols.start + c], float(block[k, c]), float(t[k])))
    return tuple(out)


def limit_note(limits, theta_end, position_error: float, qp_active_end: bool) -> str:
    """Why a pose error remains: a joint ending at its position limit ("" otherwise).

    Args:
        limits: The pair's :class:`~flexarm.control.laws.interface.JointLimits`.
        theta_end: The joint angles at the end ``(n_theta,)`` [rad or m].
        position_error: The final object position error [m].
        qp_active_end: The QP law held a bound at the last sample.
    """
    if theta_end is None or not position_error > POSE_ERROR_NOTE:
        return ""
    gap = np.minimum(theta_end - limits.lower, limits.upper - theta_end)
    j = int(np.argmin(gap))
    if not gap[j] <= LIMIT_NEAR:
        return ""
    side = "upper" if limits.upper[j] - theta_end[j] <= theta_end[j] - limits.lower[j] else "lower"
    held = " (the QP law holds it there)" if qp_active_end else ""
    return (
        f"{limits.names[j]} ends {gap[j]:.3f} rad from its {side} position limit{held}: "
        "the target needs it past the limit"
    )
