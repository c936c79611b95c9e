"""The shape of a pair configuration: its tables and keys, and what parsing makes of them.

The key tuples of every table (``TOP_KEYS``, ``ARM_KEYS``, ``TASK_KEYS``, ...;
``flexarm run --help`` and the template list them, tests keep all three equal)
and the frozen results of :func:`flexarm.control.config.loader.parse_config`:
:class:`PairConfig` with its :class:`ArmConfig` and :class:`ObjectConfig`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pinocchio as pin

from flexarm.contact.patch import ContactParameters
from flexarm.control.scenario.experiment import Experiment
from flexarm.spec import FlexibleLinkSpec

__all__ = [
    "ARM_KEYS",
    "ERD_PREFIX",
    "GRASP_KEYS",
    "GRASP_MODELS",
    "LAYOUTS",
    "OBJECT_KEYS",
    "OUTPUT_KEYS",
    "POSE_KEYS",
    "SERVO_KEYS",
    "TASK_BOOLS",
    "TASK_KEYS",
    "TASK_REQUIRED",
    "TOP_KEYS",
    "ArmConfig",
    "ObjectConfig",
    "PairConfig",
]

#: Prefix of a path under example-robot-data's ``robots/`` folder.
ERD_PREFIX = "example-robot-data:"
TOP_KEYS = ("name", "arm", "object", "task", "servo", "grasp", "output", "qp")
ARM_KEYS = ("urdf", "spec", "link", "hand", "base", "q_guess", "locked", "velocity_scale")
OBJECT_KEYS = ("mass", "size", "placement", "grasp")
POSE_KEYS = ("xyz", "rpy")
SERVO_KEYS = ("gear_ratio", "K_sp", "K_sv", "rotor_inertia")
OUTPUT_KEYS = ("layout",)
#: Grasp models of ``[grasp] model``.
GRASP_MODELS = ("rigid", "compliant")
#: Keys of ``[grasp]``: ``model`` and the :class:`~flexarm.contact.ContactParameters` fields.
GRASP_KEYS = ("model", *(f.name for f in dataclasses.fields(ContactParameters)))
LAYOUTS = ("generic", "paper")
_EXPERIMENT_FIELDS = tuple(f.name for f in dataclasses.fields(Experiment))
#: Keys of ``[task]``: the :class:`~flexarm.control.scenario.run.Experiment` fields, ``law``,
#: ``gravity``, ``controller`` (:mod:`flexarm.control.laws.registry`) and ``joint_dynamics``.
TASK_KEYS = ("law", "gravity", "controller", "joint_dynamics", *_EXPERIMENT_FIELDS)
#: Boolean keys of ``[task]``.
TASK_BOOLS = (
    "gravity_compensation",
    "velocity_feedforward",
    "friction_feedforward",
    "inertia_feedforward",
    "rest_start",
)
#: Keys ``[task]`` must give.
TASK_REQUIRED = (
    "law",
    "duration",
    "control_period",
    "physics_step",
    "K_zp",
    "K_hp",
    "internal_force",
    "internal_moment",
    "motion_distance",
    "motion_duration",
)


@dataclass(frozen=True)
class ArmConfig:
    """One arm of a configuration.

    Attributes:
        urdf: Rigid (or already flexible) URDF file.
        links: Flexible links to insert (may be empty).
        base: ``transform_base_to_world``.
        hand: Grasp frame name in the arm's URDF.
        q_guess: Initial joint guess, joint name to value [rad or m].
        locked: Joints kept rigid, joint name to value [rad or m].
        velocity_scale: Fraction of the URDF's joint velocity limits the arm
            may use, in (0, 1] (a reduced-speed mode; 1: the URDF's) [-].
    """

    urdf: Path
    links: tuple[FlexibleLinkSpec, ...]
    base: pin.SE3
    hand: str
    q_guess: Mapping[str, float]
    locked: Mapping[str, float]
    velocity_scale: float = 1.0


@dataclass(frozen=True)
class ObjectConfig:
    """The object of a configuration.

    Attributes:
        mass: Mass [kg].
        size: Box dimensions [m].
        placement: ``transform_object_to_world``; ``None`` = midway between the
            hands at the joint guess.
        grasps: ``transform_grasp_to_object`` of each hand (``None`` with
            ``placement = None``).
    """

    mass: float
    size: tuple[float, float, float]
    placement: pin.SE3 | None
    grasps: tuple[pin.SE3, pin.SE3] | None


@dataclass(frozen=True)
class PairConfig:
    """A parsed configuration file.

    Attributes:
        name: Title of the run (figure title).
        source: The file it was read from (``None`` if built from a mapping).
        arms: The two arms.
        object: The object.
        law: ``"paper"`` or ``"integral"``.
        experiment: The task's scenario parameters.
        gravity: World gravity [m/s^2].
        servo: Per actuated joint arrays ``gear_ratio`` [-], ``K_sp`` [N m/V],
            ``K_sv`` [V s/rad], ``rotor_inertia`` [kg m^2]; each a number, one
            value per joint of one arm (repeated for the other) or one per joint
            of the pair.
        layout: ``"generic"`` (any pair) or ``"paper"`` (ADAM's CSV columns
            and Fig. 8).
        grasp: ``"rigid"`` (the hands welded to the object) or ``"compliant"``
            (the object held by friction, :mod:`flexarm.contact`).
        contact: The contact parameters of a compliant grasp (``None`` if rigid).
        controller: ``[task] controller``: a name of
            :data:`flexarm.control.laws.registry.CONTROLLERS` or
            ``"package.module:factory"``; ``None``: the hybrid law ``law``.
        joint_dynamics: ``[task] joint_dynamics``: apply the URDFs' joint
            damping and Coulomb friction (default ``true``).
        qp_options: ``[qp]``: the QP law's options (:mod:`flexarm.control.config.qp_table`).
    """

    name: str
    source: Path | None
    arms: tuple[ArmConfig, ArmConfig]
    object: ObjectConfig
    law: str
    experiment: Experiment
    gravity: tuple[float, float, float]
    servo: Mapping[str, Any]
    layout: str = "generic"
    grasp: str = "rigid"
    contact: ContactParameters | None = None
    controller: str | None = None
    joint_dynamics: bool = True
    qp_options: Mapping[str, Any] | None = None
