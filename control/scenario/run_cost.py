"""The cost of a run, estimated and checked before it starts: simulated time x step rate.

A run integrates ``physics_step`` by ``physics_step`` over the rest start
(at most ``rest_time``), the compliant grasp's pre-roll and ``duration``:

.. math::

    n_{steps} = \\frac{t_{rest} + t_{pre} + t_{run}}{\\Delta t}.

A step of the ADAM pair takes about 0.1 ms on the compiled kernel and about
1 ms on the Python path (the compliant grasp's), more on larger models, so
:data:`DEFAULT_MAX_STEPS` = 1e6 steps (1000 s simulated at 1 ms: a couple of
minutes compiled, a quarter of an hour on the Python path) runs without
asking, and a run beyond it is refused with its estimate before it starts:
``duration = 1e5`` (1e8 steps, a day on the Python path) was accepted
silently. ``flexarm run`` and ``flexarm reproduce`` raise the limit with
``--max-steps``, :func:`~flexarm.control.scenario.run.run_experiment` with
``max_steps=``.
"""

from __future__ import annotations

from typing import NamedTuple

from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive

__all__ = ["DEFAULT_MAX_STEPS", "STEP_SECONDS", "RunCost", "check_run_cost", "run_cost"]

#: Physics steps a run may take without being asked for more (``--max-steps``).
DEFAULT_MAX_STEPS = 1_000_000
#: Rough wall time of one physics step of the ADAM pair [s]: compiled kernel, Python path.
STEP_SECONDS = {"compiled": 1e-4, "python": 1e-3}


class RunCost(NamedTuple):
    """What a run will integrate.

    Attributes:
        simulated: Simulated time, rest start and pre-roll included [s].
        steps: Physics steps (``simulated / physics_step``).
        physics_step: The step [s].
    """

    simulated: float
    steps: float
    physics_step: float

    def wall_time(self, path: str = "compiled") -> float:
        """A rough wall time [s] at :data:`STEP_SECONDS` of the ADAM pair on ``path``."""
        return self.steps * STEP_SECONDS[path]


def run_cost(experiment, pre_roll: float = 0.0) -> RunCost:
    """The :class:`RunCost` of ``experiment`` (plus a compliant grasp's ``pre_roll`` [s])."""
    rest = experiment.rest_time if experiment.rest_start else 0.0
    simulated = rest + pre_roll + experiment.duration
    return RunCost(simulated, simulated / experiment.physics_step, experiment.physics_step)


def _hours(seconds: float) -> str:
    if seconds < 120.0:
        return f"{seconds:.0f} s"
    if seconds < 7200.0:
        return f"{seconds / 60.0:.0f} min"
    return f"{seconds / 3600.0:.3g} h"


def check_run_cost(experiment, max_steps=DEFAULT_MAX_STEPS, pre_roll: float = 0.0) -> RunCost:
    """Refuse a run of more than ``max_steps`` physics steps, naming ``duration`` and the estimate.

    Args:
        experiment: The run's :class:`~flexarm.control.scenario.experiment.Experiment`.
        max_steps: The limit (``--max-steps``) [-].
        pre_roll: The compliant grasp's pre-roll [s].

    Raises:
        InvalidInputError: ``max_steps`` not a number > 0, or a run above it
            (field ``duration``, the estimate and how to raise the limit in the message).
    """
    limit = check_positive("max_steps", max_steps)
    cost = run_cost(experiment, pre_roll)
    if cost.steps <= limit:
        return cost
    raise InvalidInputError(
        "duration",
        experiment.duration,
        f"a run of at most {limit:.4g} physics steps (--max-steps / max_steps= raises it)",
        f"{cost.simulated:.6g} s simulated (rest start and pre-roll included) at physics_step "
        f"= {cost.physics_step:g} s is {cost.steps:.4g} steps: about "
        f"{_hours(cost.wall_time('compiled'))} on the compiled kernel, "
        f"{_hours(cost.wall_time('python'))} on the Python path for the ADAM pair",
    )
