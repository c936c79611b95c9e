"""The sample loop with the hybrid law compiled: a run that never returns to Python.

When a run's law is the symmetric hybrid law (:class:`SymmetricHybridController`
itself, ``law="paper"`` or ``"integral"``) whose active terms are all built-in ones
the kernel knows (gravity compensation, velocity and friction feed-forward, the
position integral, the posture task: :mod:`flexarm.control.scenario.compiled_terms`)
on the kernel's rigid plant (:class:`~flexarm.control.scenario.plants.KernelPlant`
without a measured-state view), :func:`run_compiled` runs the samples of
:func:`~flexarm.control.scenario.sample_loop.run_samples` in one C++ call
(:class:`flexarm.kernel_law.CompiledHybridLaw`): per sample the control period with
the command and its torque held, the sample torque, the sample into the record,
eqs. (27)-(29) and the terms, as the Python loop does, bit for bit
(:mod:`flexarm.kernel_law` says how; the friction feed-forward and the posture task
to rounding, :mod:`~flexarm.control.scenario.compiled_terms` says why). Every other law, term,
plant or setting keeps the Python loop unchanged; so does ``FLEXARM_COMPILED_LAW=0``.
(The QP law, terms included, has its own compiled run:
:mod:`flexarm.control.scenario.compiled_qp`.)

*Decisions.* The rest start before ``t = 0`` stays in Python (the Python law, the
same kernel); the compiled run takes over what it holds (command, feed-forward,
torque, the integrals). With a progress bar the samples run in chunks of
:data:`PROGRESS_CHUNK`. A singular :math:`J_{D\\theta}` stops the compiled run at
its sample, which the Python law is then given (it raises
:class:`~flexarm.exceptions.SingularityError`, as without the compiled law). The
law's :attr:`last_output` is not set by the compiled run; its :math:`\\xi`
(``integral_state``) and the position integral's :math:`\\zeta` are.
"""

from __future__ import annotations

import numpy as np

from flexarm.control.laws.gains import LAWS, PositionIntegral
from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario.compiled_terms import term_constants
from flexarm.control.scenario.plants import KernelPlant
from flexarm.kernel_law import CompiledHybridLaw, HeldState, compiled_hybrid_law

__all__ = ["PROGRESS_CHUNK", "compiled_law", "run_compiled"]

#: Samples per C++ call when a progress bar is shown.
PROGRESS_CHUNK = 25

# Methods of the law the compiled run replaces; an instance that overrides one keeps Python.
_LAW_METHODS = ("command", "law_output", "update_measured", "pinv", "_pinv", "_force_rate")


def compiled_law(ctx, plant) -> CompiledHybridLaw | None:
    """The compiled twin of the run's law, or ``None`` if the Python loop must run it.

    Args:
        ctx: The loop's context (``sample_loop._LoopContext``: the law, its hooks).
        plant: The run's plant.
    """
    law = ctx.law
    if type(plant) is not KernelPlant or plant.view is not None:
        return None
    if type(law) is not SymmetricHybridController or law.law not in LAWS:
        return None
    if any(m in vars(law) for m in _LAW_METHODS) or not ctx.trusted:
        return None
    terms = term_constants(law)
    if terms is None:
        return None
    if law.rank < 1:  # J_Dtheta of rank 0 at construction: the Python law's own failure
        return None
    damping_sq = law.damping**2 if law.damping > 0 else 0.0
    if law.damping > 0 and not damping_sq > 0:  # lambda^2 underflows: Python's branch differs
        return None
    gains = (law._rate_gain, law._force_gain, law._xi_gain, law._integral_gain)
    return compiled_hybrid_law(
        gains,
        law.servo_gain,
        law.law == "integral",
        law.rank,
        damping_sq,
        law.singular_threshold,
        terms,
    )


def run_compiled(plant: KernelPlant, ctx, law: CompiledHybridLaw, held, schedule, commands):
    """Samples ``0 ..`` of the run with the compiled law, until the end or a singular sample.

    Args:
        plant: The kernel plant.
        ctx: The loop's context.
        law: From :func:`compiled_law`.
        held: ``(command, feedforward, period_torque)`` held into sample 0: the command
            ``(n_theta,)`` [rad/s], the feed-forward torque and the torque over the first
            period [N m] (``None``: none).
        schedule: ``(first, n_sub, progress_label)``: physics steps before sample 0 and
            before each other; a tqdm label (``None``: no bar).
        commands: ``(n, n_theta)``, row ``k`` written with sample ``k``'s command [rad/s].

    Returns:
        ``(next_sample, held)``: the first sample not run (``n`` at the end) and what is
        held into it (as ``held``); a singular sample has been recorded and is given to
        the Python law (which raises) before this returns.
    """
    first, n_sub, progress_label = schedule
    d, hybrid = ctx.desired, ctx.law
    n = d.t.size
    desired = (
        np.ascontiguousarray(d.z, dtype=float),
        np.ascontiguousarray(d.z_dot, dtype=float),
        np.asarray(d.h, dtype=float),
    )
    integral = hybrid.terms.find(PositionIntegral)
    zeta = np.zeros(12) if integral is None else integral.state.copy()
    command, ff, tau = held
    state = HeldState(np.asarray(command, dtype=float), hybrid._xi.copy(), zeta, ff, tau)
    step = PROGRESS_CHUNK if progress_label is not None else n
    bar = _progress(progress_label, n)
    for begin in range(0, n, step):
        end = min(n, begin + step)
        samples = (begin, end, first, n_sub)
        state, singular = law.run(plant.kern, plant.rec, samples, desired, state,
                                  (commands, ctx.torques))  # fmt: skip
        hybrid._xi[:] = state.xi
        if integral is not None:
            integral.state[:] = state.zeta
        if singular >= 0:  # the Python law's error, at the recorded sample
            out = ctx.command(singular, plant.recorded(singular))
            commands[singular] = out.velocity_command
            return singular + 1, (out.velocity_command, out.feedforward_torque, None)
        if bar is not None:
            bar.update(end - begin)
    if bar is not None:
        bar.close()
    return n, (state.command, state.feedforward, state.period_torque)


def _progress(label, n):
    if label is None:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc=label, unit="sample")
