"""What a run asked for against what it reached: the summary every command ends with.

:func:`summarize` reads one run (:class:`~flexarm.control.scenario.result.ExperimentResult`
or the compliant grasp's ``CompliantExperimentResult``) against its
:class:`~flexarm.control.scenario.experiment.Experiment` and returns a frozen
:class:`RunSummary`; :func:`format_summary` prints it, the same for
``flexarm run`` and ``flexarm reproduce``:

* the simulated time asked and reached, and why a run ended early (the object
  lost: a contact patch left its hand's face);
* the internal force and moment, mean over the last second reached, against
  the target [N, N m];
* the final object position error [m] and orientation error [rad] (the norm of
  ``pin.log3`` of the rotation between the held orientation and the final one);
* the peak tip deflection of each flexible link along each of its two
  bending axes [m] (:meth:`~flexarm.model.FlexibleModel.tip_deflection_rows`),
  named as the CSV's columns (``delta_y13``: Fig. 8's panels (g)-(j) plot the
  ``delta_y`` ones; ``delta_z`` holds gravity's sag), :mod:`~flexarm.control.outputs.summary_notes`;
* with the paper's law, that it settles at :math:`K_{hp}/(1+K_{hp})` of the target by design;
* the peak twist of each flexible joint's spring [rad or m] (its coordinate in
  the recorded configurations, the true ones; :mod:`flexarm.joint_spec`);
* the largest deviation of the internal force and moment from their targets
  over the run, with its component and time (a spike the mean hides);
* why a final pose error remains when a joint ends at its position limit;
* the range of the squeeze :math:`{}^aF_{rx}` over the whole run [N] (a swing
  the last-second mean hides);
* the joint-limit excursions: joint-samples outside a position limit and
  above a velocity limit, and the deepest of each with its joint
  (:func:`~flexarm.control.laws.interface.limit_excursions`);
* for the QP law (:mod:`flexarm.control.laws.qp_law`), the samples with an active
  bound and the largest task velocity it gave up;
* with the compliant grasp, the largest slip of each hand [m] and whether the
  object was held to the end.

The command's exit status is :data:`EXIT_ENDED_EARLY` when a run ended early.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from flexarm.control.laws.interface import JointLimits, limit_excursions
from flexarm.control.outputs.summary_notes import (
    limit_note,
    paper_fraction,
    tip_peaks,
    wrench_excursions,
)
from flexarm.control.scenario.experiment import Experiment
from flexarm.cooperative import CooperativeSystem

__all__ = ["EXIT_ENDED_EARLY", "RunSummary", "format_summary", "summarize"]

#: Exit status of ``flexarm run`` / ``reproduce`` when a run ended before its duration
#: (0: every run reached it; 2: an input error).
EXIT_ENDED_EARLY = 3


@dataclass(frozen=True)
class RunSummary:
    """One run, asked against reached.

    Attributes:
        law: Control law.
        duration: Simulated time asked [s].
        reached: Last sample time reached [s].
        ended_early: The run stopped before ``duration``.
        reason: Why it stopped early (empty otherwise).
        window: Start and end of the averaging window of the wrench [s].
        wrench_target: Desired internal force and moment ``(6,)`` [N, N m].
        wrench_reached: Their mean over ``window`` ``(6,)`` [N, N m].
        position_error: Final object position error [m].
        orientation_error: Final object orientation error [rad].
        peak_deflection: Peak tip deflection per flexible link name [m].
        limit_violations: Most joints outside their limits at one sample
            (``None``: not recorded, the linear plant).
        limit_samples: Samples with at least one joint outside its limits.
        slip: Largest slip of each hand [m] (compliant grasp; ``None`` otherwise).
        held: The object was held to the end (always ``True`` for a rigid grasp).
        force_range: Smallest and largest :math:`{}^aF_{rx}` over the run [N].
        excursions: Joint-samples outside a position limit and above a velocity
            limit, and the deepest of each as ``(depth, joint)`` [rad or m,
            rad/s or m/s] (``None``: not recorded).
        qp: Samples with an active QP bound, samples, and the largest task
            velocity given up [m/s and rad/s mixed] (``None``: not the QP law).
        joint_deflection: Peak :math:`|e|` of each flexible joint's spring, by
            (prefixed) motor-side joint name [rad or m] (empty: no flexible joint).
        tip_peaks: ``(column, peak)`` per link and bending axis [m]
            (:func:`~flexarm.control.outputs.summary_notes.tip_peaks`).
        paper_fraction: :math:`K_{hp}/(1+K_{hp})` with the paper's law (else ``None``).
        wrench_excursions: ``(component, largest excursion, t)`` of the internal
            force [N] and moment [N m] over the run (beyond a target, or off 0).
        limit_note: Why the final pose error remains ("" when no joint ends at a limit).
    """

    law: str
    duration: float
    reached: float
    ended_early: bool
    reason: str
    window: tuple[float, float]
    wrench_target: tuple[float, ...]
    wrench_reached: tuple[float, ...]
    position_error: float
    orientation_error: float
    peak_deflection: dict
    limit_violations: int | None
    limit_samples: int
    slip: tuple[float, float] | None
    held: bool
    force_range: tuple[float, float] = (float("nan"), float("nan"))
    excursions: tuple | None = None
    qp: tuple[int, int, float] | None = None
    joint_deflection: dict = dataclasses.field(default_factory=dict)
    tip_peaks: tuple = ()
    paper_fraction: float | None = None
    wrench_excursions: tuple = ()
    limit_note: str = ""


def _held(result) -> tuple[bool, str]:
    if not hasattr(result, "contact"):
        return True, ""
    held = result.column("held")
    if held[-1] > 0.5:
        return True, ""
    return False, f"object lost at t = {result.t[-1]:.3f} s (a contact patch left its hand's face)"


def _excursions(system: CooperativeSystem, base) -> tuple | None:
    """``(position count, (depth, joint), velocity count, (depth, joint))`` of a run, or ``None``."""
    theta, theta_dot = getattr(base, "theta", None), getattr(base, "theta_dot", None)
    if theta is None or theta_dot is None or base.limit_violations is None:
        return None
    limits = JointLimits.from_system(system)
    ex = limit_excursions(limits, theta, theta_dot)
    jp, jv = int(np.argmax(ex.position_depth)), int(np.argmax(ex.velocity_depth))
    return (
        int(ex.position_count.sum()),
        (float(ex.position_depth[jp]), limits.names[jp]),
        int(ex.velocity_count.sum()),
        (float(ex.velocity_depth[jv]), limits.names[jv]),
    )


def _limit_note(system, base, position_error: float) -> str:
    theta = getattr(base, "theta", None)
    if theta is None:
        return ""
    log = getattr(base, "law_log", None) or {}
    active = "active_bounds" in log and bool(log["active_bounds"][-1])
    return limit_note(JointLimits.from_system(system), theta[-1], position_error, active)


def _qp_report(base) -> tuple[int, int, float] | None:
    log = getattr(base, "law_log", None) or {}
    if "active_bounds" not in log or "task_rate_error" not in log:
        return None
    active, error = log["active_bounds"], log["task_rate_error"]
    return int(np.count_nonzero(active)), int(active.size), float(np.max(error, initial=0.0))


def summarize(system: CooperativeSystem, result, experiment: Experiment) -> RunSummary:
    """The :class:`RunSummary` of ``result``, a run of ``experiment`` on ``system``."""
    base = getattr(result, "base", result)
    t = base.t
    held, reason = _held(result)
    # One control period of slack: the last sample is at round(duration / period) periods.
    early = t[-1] < experiment.duration - 0.5 * experiment.control_period
    if early and not reason:
        reason = f"stopped at t = {t[-1]:.3f} s"
    last = t >= t[-1] - 1.0
    reached = base.h[last, 6:12].mean(axis=0)
    if hasattr(result, "object_position"):  # the compliant grasp: the box's own pose
        p_end, R_end = result.object_position[-1], pin.exp3(result.object_rotation[-1])
        R_0 = pin.exp3(result.object_rotation[0])
    else:
        p_end, R_end, R_0 = base.z[-1, :3], pin.exp3(base.z[-1, 3:6]), pin.exp3(base.z[0, 3:6])
    target = base.motion_target[-1] if base.motion_target is not None else None
    pos_err = float("nan") if target is None else float(np.linalg.norm(p_end - target))
    rot_err = float(np.linalg.norm(pin.log3(R_0.T @ R_end)))
    fm = system.fmodel
    # Every plant's report holds the tip deflections (computed once, by report_columns).
    tips = base.report[:, 7 : 7 + 2 * len(fm.links)]
    peaks = np.linalg.norm(tips.reshape(len(t), len(fm.links), 2), axis=2).max(axis=0)
    lv = base.limit_violations
    slip = None
    if hasattr(result, "contact"):
        slip = (float(result.column("slip_1").max()), float(result.column("slip_2").max()))
    qp = _qp_report(base)
    return RunSummary(
        law=base.law,
        duration=float(experiment.duration),
        reached=float(t[-1]),
        ended_early=bool(early),
        reason=reason,
        window=(float(t[last][0]), float(t[-1])),
        wrench_target=tuple(float(x) for x in experiment.internal_wrench()),
        wrench_reached=tuple(float(x) for x in reached),
        position_error=pos_err,
        orientation_error=rot_err,
        peak_deflection={s.link: float(p) for s, p in zip(fm.links, peaks, strict=True)},
        limit_violations=None if lv is None else int(np.max(lv, initial=0)),
        limit_samples=0 if lv is None else int(np.count_nonzero(lv)),
        slip=slip,
        held=held,
        force_range=(float(base.h[:, 6].min()), float(base.h[:, 6].max())),
        excursions=_excursions(system, base),
        qp=qp,
        joint_deflection=_joint_peaks(fm, base),
        tip_peaks=tip_peaks(fm, tips),
        paper_fraction=paper_fraction(base.law, experiment),
        wrench_excursions=wrench_excursions(t, base.h[:, 6:12], experiment.internal_wrench()),
        limit_note=_limit_note(system, base, pos_err),
    )


def _joint_peaks(fm, base) -> dict:
    """Peak :math:`|e|` of each flexible joint's spring over the run [rad or m] (``{}``: none)."""
    qs = getattr(base, "configurations", None)
    if not fm.joints or qs is None:
        return {}
    return {
        spec.joint: float(np.max(np.abs(qs[:, s.idx_q] - s.rest)))
        for spec, s in zip(fm.joints, fm.joint_springs, strict=True)
    }


def _vec(x, digits=3) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in x) + "]"


def format_summary(summary: RunSummary) -> str:
    """The summary as the commands print it (several lines, units on every number)."""
    s = summary
    state = "ENDED EARLY: " + s.reason if s.ended_early else "ran to the end"
    head = f"{s.law} law: {s.reached:.3f} s of {s.duration:.3f} s simulated, {state}"
    if s.slip is not None:
        held = "object HELD to the end" if s.held else "object LOST (dropped)"
        head += f"; {held}"
    window = f"mean over t = {s.window[0]:.3f}-{s.window[1]:.3f} s"
    lines = [
        head,
        f"  internal force  F_r [N]:   asked {_vec(s.wrench_target[:3])}, "
        f"reached {_vec(s.wrench_reached[:3])} ({window})",
        f"  internal moment N_r [N m]: asked {_vec(s.wrench_target[3:], 4)}, "
        f"reached {_vec(s.wrench_reached[3:], 4)}",
        *_paper_line(s),
        f"  final object pose error: {1e3 * s.position_error:.3f} mm, "
        f"{s.orientation_error:.2e} rad" + (f" ({s.limit_note})" if s.limit_note else ""),
        *_deflection_lines(s),
    ]
    if s.joint_deflection:
        lines.append(
            "  peak joint-spring deflection [mrad or mm]: "
            + ", ".join(f"{k} {1e3 * v:.4f}" for k, v in s.joint_deflection.items())
        )
    lines.append(
        f"  internal force F_rx over the run: from {s.force_range[0]:.3f} "
        f"to {s.force_range[1]:.3f} N"
    )
    lines += _excursion_lines(s)
    lines.append(_limits_line(s))
    if s.qp is not None:
        lines.append(
            f"  QP law: a bound active at {s.qp[0]} of {s.qp[1]} samples; task velocity "
            f"given up at most {s.qp[2]:.3g} (m/s and rad/s, the task's metric)"
        )
    if s.slip is not None:
        lines.append(
            f"  largest slip: hand 1 {1e3 * s.slip[0]:.3f} mm, hand 2 {1e3 * s.slip[1]:.3f} mm"
        )
    return "\n".join(lines)


def _paper_line(s: RunSummary) -> list[str]:
    """The paper law's shortfall, by design (``[]`` for the other laws)."""
    if s.paper_fraction is None:
        return []
    f, target = s.paper_fraction, np.asarray(s.wrench_target)
    k = int(np.argmax(np.abs(target)))
    unit = "N" if k < 3 else "N m"
    return [
        f"  (the paper's law settles at K_hp/(1+K_hp) = {f:.3f} of a force or moment asked, "
        f"by design: {f * target[k]:.4g} {unit} of {target[k]:.4g} {unit} here; the "
        "integral law reaches it)"
    ]


def _deflection_lines(s: RunSummary) -> list[str]:
    """The peak tip deflections per bending axis (the CSV's columns), or per link (norm)."""
    if not s.tip_peaks:
        return [
            "  peak tip deflection [mm]: "
            + ", ".join(f"{k} {1e3 * v:.3f}" for k, v in s.peak_deflection.items())
        ]
    adam = s.tip_peaks[0][0].startswith("delta_")
    what = (
        "Fig. 8 (g)-(j) plot the delta_y columns; delta_z holds gravity's sag"
        if adam
        else "along each link's two bending axes, gravity's sag included"
    )
    return [
        f"  peak tip deflection |delta| [mm] ({what}): "
        + ", ".join(f"{k} {1e3 * v:.3f}" for k, v in s.tip_peaks)
    ]


def _excursion_lines(s: RunSummary) -> list[str]:
    if not s.wrench_excursions:
        return []
    (fc, fv, ft), (mc, mv, mt) = s.wrench_excursions
    return [
        f"  largest excursion over the run (beyond a target, or off 0): {fc} {fv:.3g} N at "
        f"t = {ft:.3f} s, {mc} {mv:.3g} N m at t = {mt:.3f} s"
    ]


def _limits_line(s: RunSummary) -> str:
    if s.limit_violations is None:
        return "  joint limits: not recorded (linear plant)"
    if s.excursions is None:
        if not s.limit_violations:
            return "  joint limits: none violated"
        return (
            f"  joint limits: up to {s.limit_violations} joint(s) outside, at "
            f"{s.limit_samples} samples (column limit_violations)"
        )
    n_pos, (d_pos, j_pos), n_vel, (d_vel, j_vel) = s.excursions
    if not (n_pos or n_vel):
        return "  joint limits: none violated (position and velocity)"
    parts = []
    if n_pos:
        parts.append(f"position {n_pos} joint-samples outside (deepest {d_pos:.3f} rad, {j_pos})")
    if n_vel:
        parts.append(f"velocity {n_vel} joint-samples above (worst +{d_vel:.3f} rad/s, {j_vel})")
    return "  joint limits left: " + "; ".join(parts)
