"""A cooperative pair from one TOML configuration file (``flexarm run``).

The file names, for each of the two arms (``[[arm]]``, exactly two), its rigid
URDF and flexible links, base pose, hand frame, initial joint guess and locked
joints; for the object (``[object]``) its mass, size, pose and grasp points;
for the task (``[task]``, ``[servo]``) the law, internal wrench, motion, gains,
servo and durations; optionally ``[output]``. See ``examples/*.toml``::

    name = "two Pandas squeeze a box"

    [[arm]]
    urdf = "example-robot-data:panda_description/urdf/panda.urdf"
    hand = "panda_hand_tcp"                       # grasp frame
    base = { xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }   # [m], [rad]
    q_guess = { panda_joint2 = 0.3, panda_joint4 = -2.0 }      # others: neutral
    locked = { panda_finger_joint1 = 0.02 }      # kept rigid [rad or m]
    [[arm.link]]                                  # or: spec = "links.toml"
    link = "panda_link4"
    length = 0.39
    EI = 400.0
    axes = ["x", "z"]

    [object]
    mass = 1.0                                    # [kg]
    size = [0.2, 0.1, 0.1]                        # [m]
    placement = { xyz = [0.4, 0.0, 0.4], rpy = [0.0, 0.0, 0.0] }  # or "between_hands"
    grasp = [{ xyz = [-0.1, 0, 0], rpy = [...] }, { xyz = [0.1, 0, 0], rpy = [...] }]

    [task]                                        # Experiment fields, plus law and gravity
    law = "integral"
    ...

    [grasp]                                       # optional; default model = "rigid"
    model = "compliant"                           # the box held by friction
    friction_coefficient = 0.2                    # ContactParameters fields [SI]

Paths are relative to the file; ``example-robot-data:<path>`` is a path under
example-robot-data's ``robots/`` folder and ``flexarm:<path>`` one of
flexarm's own files (``flexarm:urdf/adam_arm.urdf``, :mod:`flexarm.package_files`),
so a configuration copied anywhere still finds them. Every table accepts only its own keys:
an unknown key or a missing value raises
:class:`~flexarm.exceptions.InvalidInputError` naming it (``arm[1].hand``).

``placement = "between_hands"`` puts the object midway between the hands at
the joint guess (:func:`flexarm.cooperative.box_between_hands`, how the ADAM
pair is built); otherwise :func:`flexarm.grasp.solve_grasp` moves the joints
from the guess until both hands hold the object at its grasp points.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.contact.patch import ContactParameters
from flexarm.control.config.qp_table import parse_qp_options
from flexarm.control.config.schema import (
    ARM_KEYS,
    GRASP_KEYS,
    GRASP_MODELS,
    LAYOUTS,
    OBJECT_KEYS,
    OUTPUT_KEYS,
    SERVO_KEYS,
    TASK_BOOLS,
    TASK_KEYS,
    TASK_REQUIRED,
    TOP_KEYS,
    ArmConfig,
    ObjectConfig,
    PairConfig,
)
from flexarm.control.config.tables import (
    check_hand_frame,
    fraction,
    joint_map,
    pose,
    resolve_path,
    table,
    vector,
)
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.experiment_checks import prefixed
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import read_text_file
from flexarm.spec import load_specs, specs_from_dicts

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "ARM_KEYS",
    "GRASP_KEYS",
    "OBJECT_KEYS",
    "OUTPUT_KEYS",
    "SERVO_KEYS",
    "TASK_KEYS",
    "TOP_KEYS",
    "ArmConfig",
    "ObjectConfig",
    "PairConfig",
    "check_hand_frame",
    "load_config",
    "parse_config",
    "resolve_path",
]


def _arm(data, field: str, base_dir: Path) -> ArmConfig:
    d = table(data, field, ARM_KEYS, ("urdf", "hand", "q_guess"))
    urdf = resolve_path(d["urdf"], base_dir, f"{field}.urdf")
    if "spec" in d and "link" in d:
        raise InvalidInputError(f"{field}.spec", d["spec"], "either spec or [[arm.link]], not both")
    if "spec" in d:
        links = tuple(load_specs(resolve_path(d["spec"], base_dir, f"{field}.spec")))
    elif "link" in d:
        if not isinstance(d["link"], list):
            raise InvalidInputError(f"{field}.link", d["link"], "[[arm.link]] tables")
        links = tuple(specs_from_dicts(d["link"], source=f"{field}.link"))
    else:
        links = ()
    if not isinstance(d["hand"], str) or not d["hand"]:
        raise InvalidInputError(f"{field}.hand", d["hand"], "a frame name")
    base = pose(d["base"], f"{field}.base") if "base" in d else pin.SE3.Identity()
    return ArmConfig(
        urdf=urdf,
        links=links,
        base=base,
        hand=d["hand"],
        q_guess=joint_map(d["q_guess"], f"{field}.q_guess"),
        locked=joint_map(d.get("locked", {}), f"{field}.locked"),
        velocity_scale=fraction(d.get("velocity_scale", 1.0), f"{field}.velocity_scale"),
    )


def _object(data) -> ObjectConfig:
    d = table(data, "object", OBJECT_KEYS, ("mass", "size", "placement"))
    mass = d["mass"]
    if isinstance(mass, bool) or not isinstance(mass, int | float) or not mass > 0:
        raise InvalidInputError("object.mass", mass, "a mass > 0 [kg]")
    size = vector(d["size"], "object.size", 3)
    if min(size) <= 0:
        raise InvalidInputError("object.size", d["size"], "three sizes > 0 [m]")
    placement = d["placement"]
    if d.get("grasp") in GRASP_MODELS:
        raise InvalidInputError(
            "object.grasp",
            d["grasp"],
            "the hands' grasp points (two pose tables)",
            f"the grasp model goes in [grasp]: model = {d['grasp']!r}",
        )
    if placement == "between_hands":
        if "grasp" in d:
            raise InvalidInputError(
                "object.grasp", d["grasp"], "no grasp points with placement = 'between_hands'"
            )
        return ObjectConfig(float(mass), size, None, None)
    if isinstance(placement, str):
        raise InvalidInputError("object.placement", placement, "'between_hands' or a pose table")
    if "grasp" not in d:
        raise InvalidInputError("object.grasp", None, "a value (key missing)")
    grasp = d["grasp"]
    if not isinstance(grasp, list) or len(grasp) != 2:
        raise InvalidInputError("object.grasp", grasp, "two pose tables (one per hand)")
    grasps = tuple(pose(g, f"object.grasp[{i}]") for i, g in enumerate(grasp))
    return ObjectConfig(float(mass), size, pose(placement, "object.placement"), grasps)


def _task(data):
    d = table(data, "task", TASK_KEYS, TASK_REQUIRED)
    law = d.pop("law")
    if law not in ("paper", "integral"):
        raise InvalidInputError("task.law", law, "'paper' or 'integral'")
    if law == "integral" and "K_i" not in d:
        raise InvalidInputError("task.K_i", None, "a value (the integral law needs K_i)")
    gravity = vector(d.pop("gravity", (0.0, 0.0, -9.81)), "task.gravity", 3)
    controller = d.pop("controller", None)
    if controller is not None and (not isinstance(controller, str) or not controller):
        raise InvalidInputError(
            "task.controller", controller, "a controller name or 'package.module:factory'"
        )
    joint_dynamics = d.pop("joint_dynamics", True)
    if not isinstance(joint_dynamics, bool):
        raise InvalidInputError("task.joint_dynamics", joint_dynamics, "true or false")
    for key in ("selection", "motion_direction"):
        if key in d:
            d[key] = tuple(vector(d[key], f"task.{key}", 12 if key == "selection" else 3))
    for key in ("internal_force", "internal_moment"):
        if isinstance(d[key], list):
            d[key] = vector(d[key], f"task.{key}", 3)
    for key, value in d.items():
        if key in ("selection", "motion_direction", "internal_force", "internal_moment"):
            continue
        if key in TASK_BOOLS:
            if not isinstance(value, bool):
                raise InvalidInputError(f"task.{key}", value, "true or false")
        elif isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(f"task.{key}", value, "a number")
        else:
            d[key] = float(value)
    try:
        exp = Experiment(**d)
        exp.internal_wrench()  # validates the force/moment forms
        exp.steps_per_sample()
    except InvalidInputError as exc:
        raise prefixed(exc, "task") from exc
    return law, exp, gravity, controller, joint_dynamics


def _servo(data) -> dict:
    d = table(data, "servo", SERVO_KEYS, SERVO_KEYS)
    out = {}
    for key, value in d.items():
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"servo.{key}", value, "a number or a list of numbers")
        out[key] = tuple(float(x) for x in arr)
    return out


def _grasp(data) -> tuple[str, ContactParameters | None]:
    d = table(data, "grasp", GRASP_KEYS)
    model = d.pop("model", "rigid")
    if model not in GRASP_MODELS:
        raise InvalidInputError("grasp.model", model, f"one of {', '.join(GRASP_MODELS)}")
    if model == "rigid":
        if d:
            key = sorted(d)[0]
            raise InvalidInputError(
                f"grasp.{key}", d[key], "no contact parameters with model = 'rigid'"
            )
        return model, None
    try:
        return model, ContactParameters(**d)
    except InvalidInputError as exc:  # name the field as the file spells it
        raise prefixed(exc, "grasp") from exc


def parse_config(data: Mapping, base_dir: str | Path = ".", source=None) -> PairConfig:
    """A :class:`PairConfig` from parsed TOML (paths relative to ``base_dir``).

    Raises:
        InvalidInputError: an unknown key, a missing value or a bad value,
            named by its path in the file (``task.K_zp``, ``arm[1].hand``).
    """
    base_dir = Path(base_dir)
    d = table(data, "", TOP_KEYS, ("arm", "object", "task", "servo"))
    arms = d["arm"]
    if not isinstance(arms, list) or len(arms) != 2:
        raise InvalidInputError("arm", arms, "exactly two [[arm]] tables")
    arm_cfgs = tuple(_arm(a, f"arm[{i}]", base_dir) for i, a in enumerate(arms))
    law, exp, gravity, controller, joint_dynamics = _task(d["task"])
    output = table(d.get("output", {}), "output", OUTPUT_KEYS)
    layout = output.get("layout", "generic")
    if layout not in LAYOUTS:
        raise InvalidInputError("output.layout", layout, f"one of {LAYOUTS}")
    name = d.get("name", source.stem if source is not None else "pair")
    if not isinstance(name, str):
        raise InvalidInputError("name", name, "a string")
    grasp, contact = _grasp(d.get("grasp", {}))
    return PairConfig(
        name=name,
        source=source,
        arms=arm_cfgs,
        object=_object(d["object"]),
        law=law,
        experiment=exp,
        gravity=gravity,
        servo=_servo(d["servo"]),
        layout=layout,
        grasp=grasp,
        contact=contact,
        controller=controller,
        joint_dynamics=joint_dynamics,
        qp_options=parse_qp_options(d.get("qp", {}), controller) or None,
    )


def load_config(path: str | Path) -> PairConfig:
    """Read a configuration file (see the module docstring).

    Raises:
        InvalidInputError: unreadable file or invalid TOML (field ``config``),
            or any error of :func:`parse_config`.
    """
    text = read_text_file("config", path, "a TOML configuration file")
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("config", str(path), "valid TOML", str(exc)) from exc
    return parse_config(data, path.resolve().parent, path.resolve())
