"""The control laws and their terms (may import :mod:`flexarm` only).

The law interface (:mod:`~flexarm.control.laws.interface`: what a sampled law
is given and returns), the symmetric hybrid law of eqs. 26-30
(:mod:`~flexarm.control.laws.hybrid`) with its terms
(:mod:`~flexarm.control.laws.terms`: posture task, velocity feed-forward, the
:math:`K_{zi}` integral, gravity compensation, friction and inertia feed-forward),
the QP law with the joint limits as bounds (:mod:`~flexarm.control.laws.qp_law`,
its limits :mod:`~flexarm.control.laws.limits`, box QP, prediction and re-timing)
and the registry of laws by name (:mod:`~flexarm.control.laws.registry`).
"""

from __future__ import annotations

from flexarm.control.laws.base import (
    Controller,
)
from flexarm.control.laws.box_qp import (
    WarmBoxQP,
)
from flexarm.control.laws.friction_feedforward import (
    FrictionFeedforward,
)
from flexarm.control.laws.gains import (
    LAWS,
    PositionIntegral,
    diag12,
    law_gains,
    selection_diagonal,
)
from flexarm.control.laws.gravity_compensation import (
    GravityCompensation,
)
from flexarm.control.laws.hybrid import (
    ControlOutput,
    SymmetricHybridController,
    TaskMeasurement,
)
from flexarm.control.laws.inertia_feedforward import (
    InertiaFeedforward,
)
from flexarm.control.laws.interface import (
    ControlLaw,
    ControlSample,
    JointLimits,
    LawOutput,
    LimitExcursions,
    SampledLaw,
    add_torques,
    as_law_output,
    check_law,
    hand_wrenches_from_task,
    has_trusted_output,
    limit_excursions,
    measure_task,
    task_jacobian,
    task_jacobian_from,
    trusted_output,
)
from flexarm.control.laws.limits import (
    UNBOUNDED_RATE,
    EffortLimit,
    Limit,
    LimitList,
    LimitSetup,
    PositionLimit,
    VelocityLimit,
    default_limits,
)
from flexarm.control.laws.posture import (
    DEFAULT_POSTURE_GAIN,
    PostureTask,
    PostureTerm,
    check_posture_gain,
    joint_angles,
    posture_task,
    theta_q_indices,
)
from flexarm.control.laws.qp_law import (
    BOUND_KINDS,
    LOG_COLUMNS,
    LimitQP,
    LimitSolution,
    QPHybridController,
)
from flexarm.control.laws.qp_prediction import (
    CommandPredictor,
)
from flexarm.control.laws.registry import (
    CONTROLLERS,
    make_controller,
)
from flexarm.control.laws.retiming import (
    PlanRetimer,
)
from flexarm.control.laws.task_kinematics import (
    TaskKinematics,
)
from flexarm.control.laws.terms import (
    TERM_KINDS,
    FeedforwardStep,
    LawSetup,
    TaskStep,
    Term,
    TermList,
)
from flexarm.control.laws.velocity_feedforward import (
    VelocityFeedforward,
)

__all__ = [
    "BOUND_KINDS",
    "CONTROLLERS",
    "DEFAULT_POSTURE_GAIN",
    "LAWS",
    "LOG_COLUMNS",
    "TERM_KINDS",
    "UNBOUNDED_RATE",
    "CommandPredictor",
    "ControlLaw",
    "ControlOutput",
    "ControlSample",
    "Controller",
    "EffortLimit",
    "FeedforwardStep",
    "FrictionFeedforward",
    "GravityCompensation",
    "InertiaFeedforward",
    "JointLimits",
    "LawOutput",
    "LawSetup",
    "Limit",
    "LimitExcursions",
    "LimitList",
    "LimitQP",
    "LimitSetup",
    "LimitSolution",
    "PlanRetimer",
    "PositionIntegral",
    "PositionLimit",
    "PostureTask",
    "PostureTerm",
    "QPHybridController",
    "SampledLaw",
    "SymmetricHybridController",
    "TaskKinematics",
    "TaskMeasurement",
    "TaskStep",
    "Term",
    "TermList",
    "VelocityFeedforward",
    "VelocityLimit",
    "WarmBoxQP",
    "add_torques",
    "as_law_output",
    "check_law",
    "check_posture_gain",
    "default_limits",
    "diag12",
    "hand_wrenches_from_task",
    "has_trusted_output",
    "joint_angles",
    "law_gains",
    "limit_excursions",
    "make_controller",
    "measure_task",
    "posture_task",
    "selection_diagonal",
    "task_jacobian",
    "task_jacobian_from",
    "theta_q_indices",
    "trusted_output",
]
