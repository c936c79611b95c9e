"""The sample loop with the QP law compiled: a run that never returns to Python.

When a run's law is exactly the built-in QP law
(:class:`~flexarm.control.laws.qp_law.QPHybridController` itself, ``law="paper"`` or
``"integral"``) with only built-in limits (:class:`VelocityLimit`,
:class:`PositionLimit`, :class:`EffortLimit`) and built-in terms it knows (velocity
feed-forward, the posture task, gravity compensation, inertia feed-forward), its
re-timing (if any) the shipped Gram look-ahead on a quintic plan, on the kernel's rigid
plant (:class:`~flexarm.control.scenario.plants.KernelPlant` without a measured-state
view), :func:`run_compiled_qp` runs the rest start and every sample in the kernel
(:class:`flexarm.kernel_qp_law.CompiledQPLaw`): per sample the period, the sample
torque, the record's row, the law, as the Python loop does. Anything else (a user's
subclass or term or limit, friction feed-forward, the position integral, the SVD
look-ahead, ``FLEXARM_COMPILED_LAW=0``) keeps the Python loop and law unchanged.

**To rounding.** The compiled law is not bit for bit the Python one (Eigen's products
and SVDs, ProxSuite's iterations within ``eps_abs``); ``tests/test_kernel_qp_law.py``
compares both on every shipped example that uses the QP law, every CSV column and the
log's active bounds, with the tolerance it derives there.

*Decisions.* ``start_acceleration`` (the rest start's test) keeps the Python law,
which is then reset, as :func:`~flexarm.control.scenario.rest.settle` does. After the
run the Python law holds the compiled one's :math:`\\xi`, re-timing state and log
(:meth:`~flexarm.control.laws.qp_law.QPHybridController.log`); its
``last_solution``, ``last_qp`` and ``last_output`` are not set.
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.gains import LAWS
from flexarm.control.laws.gravity_compensation import GravityCompensation
from flexarm.control.laws.inertia_feedforward import InertiaFeedforward
from flexarm.control.laws.limits import EffortLimit, PositionLimit, VelocityLimit
from flexarm.control.laws.lookahead import LawInverse
from flexarm.control.laws.posture import PostureTerm
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.control.laws.retiming import PlanRetimer
from flexarm.control.laws.velocity_feedforward import VelocityFeedforward
from flexarm.control.scenario.plants import KernelPlant
from flexarm.control.scenario.rest import REST_ACCELERATION, start_acceleration
from flexarm.control.scenario.sample_log import RestStart
from flexarm.control.scenario.trajectory import QuinticTrajectory
from flexarm.kernel_qp_law import LOG_WIDTH, HeldInputs, compiled_qp_law, model_setup

__all__ = ["PROGRESS_CHUNK", "posture_setup", "qp_setup", "run_compiled_qp"]

#: Samples per C++ call when a progress bar is shown.
PROGRESS_CHUNK = 25

_TERMS = (VelocityFeedforward, PostureTerm, GravityCompensation, InertiaFeedforward)
_LIMITS = (VelocityLimit, PositionLimit, EffortLimit)
# Methods of the law the compiled run replaces; an instance that overrides one keeps Python.
_LAW_METHODS = (
    "command", "law_output", "update_measured", "pinv", "_pinv", "_force_rate", "_solution",
    "build", "solve", "box", "bounds", "inside_box", "feedforward", "commanded_acceleration",
    "sample_torque", "task_jacobian", "measure",
)  # fmt: skip


def qp_setup(ctx, plant) -> dict | None:
    """The compiled law's setup (arrays by name) of the run's law, or ``None`` if Python must run it.

    Args:
        ctx: The loop's context (``sample_loop._LoopContext``: the law, its hooks).
        plant: The run's plant.
    """
    law = ctx.law
    if type(plant) is not KernelPlant or plant.view is not None or not ctx.trusted:
        return None
    if type(law) is not QPHybridController or law.law not in LAWS or law.rank < 1:
        return None
    if any(m in vars(law) for m in _LAW_METHODS) or ctx._theta_q is None:
        return None
    active = [t for t in law.terms.terms if t.active]
    if any(type(t) not in _TERMS for t in active) or len({type(t) for t in active}) < len(active):
        return None
    if any(type(lim) not in _LIMITS for lim in law.limits):
        return None
    retime = _retime_setup(law, ctx.desired.trajectory)
    if retime is False:
        return None
    kinds = {type(t) for t in active}
    setup = {
        "rate_gain": law._rate_gain, "force_gain": law._force_gain, "xi_gain": law._xi_gain,
        "integral_gain": law._integral_gain, "servo_gain": law.servo_gain,
        "selection": law.selection, "integral": law.law == "integral", "rank": int(law.rank),
        "damping": float(law.damping), "singular_threshold": float(law.singular_threshold),
        "control_period": float(law.control_period), "row_weights": law._row_weights,
        "posture_weight": float(law.posture_weight), "eps_abs": float(law.eps_abs),
        "always_solve": bool(law.always_solve), "limits": _limit_setup(law),
        "velocity_feedforward": VelocityFeedforward in kinds,
        "gravity": GravityCompensation in kinds, "inertia": InertiaFeedforward in kinds,
        "theta_idx_q": [int(i) for i in ctx._theta_q], **model_setup(law.system),
    }  # fmt: skip
    if PostureTerm in kinds:
        setup["posture"] = posture_setup(law)
    if retime is not None:
        setup["retimer"] = retime
    return setup


def _limit_setup(law) -> list:
    """The limits as ``(kind, a, b, gain)`` (``kernel/src/qp_law.hpp``'s ``LimitSpec``)."""
    out = []
    for lim in law.limits:
        if isinstance(lim, VelocityLimit):
            out.append((1, -lim.rate_bound, lim.rate_bound, 0.0))
        elif isinstance(lim, PositionLimit):
            out.append((2, lim.lower, lim.upper, float(lim.rate_gain)))
        else:
            out.append((3, np.asarray(lim.effort, float), np.asarray(lim.servo_gain, float), 0.0))
    return out


def posture_setup(law) -> dict:
    """The posture task's arrays for the kernel (its active arms, gains, nominal configuration)."""
    task = law.posture.task
    arms = task.active_arms
    return {
        "gain": task.gain,
        "q_nominal": task.q_nominal,
        "arm_index": list(arms),
        "arm_v": [[int(i) for i in law.system.arms[a].theta_idx_v] for a in arms],
        "arm_cols": [[int(i) for i in task.arm_columns[a]] for a in arms],
        "arm_rank": [int(task.arm_ranks[a]) for a in arms],
    }


def _retime_setup(law, trajectory):
    """The re-timing's setup, ``None`` without re-timing, ``False`` where Python must run it."""
    r = law.retimer
    if r is None:
        return None
    if type(r) is not PlanRetimer or r.lookahead != "gram" or r.trajectory is not trajectory:
        return False
    if type(trajectory) is not QuinticTrajectory:
        return False
    if LawInverse.of(law.pinv, min(12, law.servo_gain.size)) is None:
        return False
    return {
        "start": trajectory.start, "goal": trajectory.goal, "t0": float(trajectory.t0),
        "duration": float(trajectory.duration), "selection3": law.selection[:3].copy(),
        "cap": r.fraction * np.asarray(law.limits.velocity_bound, dtype=float),
        "horizon": float(r.horizon), "bandwidth": float(r.bandwidth), "steps": int(r.steps),
        "refresh": int(r.refresh),
    }  # fmt: skip


def run_compiled_qp(plant, ctx, q0, n_sub: int, rest: tuple, progress_label=None):
    """The rest start and the samples with the compiled QP law: the run's ``SampleLog``.

    ``None`` (nothing run) when :func:`qp_setup` refuses the run or the kernel has no
    compiled QP law; then the Python loop runs it.

    Args:
        plant: The run's plant.
        ctx: The loop's context.
        q0: Initial configuration [rad, m].
        n_sub: Physics steps per control period.
        rest: ``(rest_periods, rest_tolerance)`` of :func:`~flexarm.control.scenario.sample_loop.run_samples`.
        progress_label: A tqdm label (``None``: no bar).
    """
    setup = qp_setup(ctx, plant)
    law = None if setup is None else compiled_qp_law(setup, ctx.n_theta)
    if law is None:
        return None
    held = HeldInputs(np.zeros(ctx.n_theta), None, None)
    record = None
    if rest[0]:  # rest.settle, its loop compiled
        ctx.rest_targets = (ctx.desired.z[0].copy(), np.zeros(12))
        acc = start_acceleration(ctx, q0)
        ctx.law.reset()
        record = RestStart(0, acc, 0.0)
    if record is not None and record.acceleration >= REST_ACCELERATION:
        scratch = plant.kern.sample_record(1, plant.gain)
        z_rest = ctx.rest_targets[0]
        held, periods, v_max = law.settle(plant.kern, scratch, z_rest, n_sub, rest, held)
        record = RestStart(periods, record.acceleration, v_max)
    first = n_sub if record is not None and record.periods else 0
    commands = _samples(plant, ctx, law, held, (first, n_sub), progress_label)
    return plant.log(commands, ctx.torques, record)


def _samples(plant, ctx, law, held, steps, progress_label) -> np.ndarray:
    """Samples ``0 .. n - 1`` in chunks (one call without a bar); the commands ``(n, n_theta)``."""
    d = ctx.desired
    n = d.t.size
    desired = (np.ascontiguousarray(d.z, float), np.ascontiguousarray(d.z_dot, float), d.h)
    commands = np.zeros((n, ctx.n_theta))
    log = np.zeros((n, LOG_WIDTH))
    outputs = (commands, ctx.torques, log)
    step = PROGRESS_CHUNK if progress_label is not None else max(n, 1)
    bar = None
    if progress_label is not None:
        from tqdm import tqdm

        bar = tqdm(total=n, desc=progress_label, unit="sample")
    first, n_sub = steps
    for begin in range(0, n, step):
        end = min(n, begin + step)
        held = law.run(plant.kern, plant.rec, (begin, end, first, n_sub), desired, outputs, held)
        if bar is not None:
            bar.update(end - begin)
    if bar is not None:
        bar.close()
    _hand_back(ctx.law, law, log)
    return commands


def _hand_back(qp: QPHybridController, law, log: np.ndarray) -> None:
    """The Python law's state after the run: xi, the re-timing's, the log's rows.

    ``qp.compiled_run`` (set by a compiled run only) is the run's
    :class:`~flexarm.kernel_qp_law.CompiledQPLaw`: its ``law_seconds`` per ``samples`` is
    what ``benchmarks/bench_controller.py`` prints.
    """
    qp.compiled_run = law
    qp._xi[:] = law.xi
    state = law.retimer_state
    if state is not None:
        r = qp.retimer
        r.tau, r.rate, r.rate_dot, r.last_target = state
    qp._rows = [
        (float(a), int(b), int(c), bool(d), float(e), float(f), float(g), float(h))
        for a, b, c, d, e, f, g, h in log.tolist()
    ]
