"""Build and run a pair from a configuration (``flexarm run CONFIG.toml --out DIR``).

:func:`build_pair` turns a :class:`~flexarm.control.config.loader.PairConfig` into an
inspectable :class:`Pair` (the flexible URDFs, the grasp solution, the
:class:`~flexarm.cooperative.CooperativeSystem` and its servos);
:func:`run_pair` runs the task on it and writes ``run.csv``, ``run.png``, the
flexible URDFs (``arm1_flex.urdf``, ``arm2_flex.urdf``), the combined model
``pair.urdf`` and ``playback.npz`` (for ``flexarm view``).

The servo arrays give the armature :math:`G_r^2 J_m` of each actuated joint, so
the system's armature and the servo's match by construction.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from flexarm.control.config.loader import PairConfig, check_hand_frame, load_config
from flexarm.control.config.qp_table import qp_factory
from flexarm.control.outputs.summary import RunSummary, summarize
from flexarm.control.scenario.run import ExperimentResult, run_experiment, write_csv
from flexarm.control.scenario.servo import VelocityServo
from flexarm.cooperative import CooperativeSystem, RigidObject, box_between_hands, combine_urdfs
from flexarm.exceptions import InvalidInputError
from flexarm.grasp import GraspSolution, solve_grasp
from flexarm.joints import set_joint_values
from flexarm.model import FlexibleModel
from flexarm.urdf_read import read_urdf_text
from flexarm.urdf_swap import make_flexible

__all__ = [
    "Pair",
    "RunOutput",
    "build_pair",
    "config_controller",
    "config_plant",
    "run_pair",
    "write_run_files",
]

PREFIXES = ("arm1_", "arm2_")


@dataclass(frozen=True, eq=False)
class Pair:
    """A pair built from a configuration.

    Attributes:
        config: The configuration.
        flexible_urdfs: The two arms' flexible URDF texts.
        grasp: The grasp solution (``q`` in which both hands hold the object).
        system: The cooperative system.
        servo: The velocity servos, in the system's actuated-joint order.
    """

    config: PairConfig
    flexible_urdfs: tuple[str, str]
    grasp: GraspSolution
    system: CooperativeSystem
    servo: VelocityServo


class RunOutput(NamedTuple):
    """Result of :func:`run_pair`.

    Attributes:
        pair: The pair.
        result: The run (a ``CompliantExperimentResult`` with a compliant grasp).
        files: Written files by name (empty without ``out_dir``).
        summary: Asked against reached (:mod:`flexarm.control.outputs.summary`).
    """

    pair: Pair
    result: ExperimentResult
    files: dict
    summary: RunSummary


def _servo_array(value, n_arm: tuple[int, int], key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    n = sum(n_arm)
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.size == n_arm[0] == n_arm[1]:
        return np.tile(arr, 2)
    if arr.size == n:
        return arr
    raise InvalidInputError(
        f"servo.{key}", value, f"a number, {n_arm[0]} values (one arm) or {n} values (the pair)"
    )


def build_pair(config: PairConfig | str | Path) -> Pair:
    """The flexible URDFs, grasp, system and servos of a configuration.

    Raises:
        GraspError: no configuration puts both hands at their grasp points.
        InvalidInputError: bad joint names or values, frames, servo sizes.
    """
    if not isinstance(config, PairConfig):
        config = load_config(config)
    urdfs = tuple(
        make_flexible(arm.urdf, list(arm.links)) if arm.links else read_urdf_text(arm.urdf)
        for arm in config.arms
    )
    bases = [arm.base for arm in config.arms]
    locked = _prefixed(config, "locked")
    probe = FlexibleModel.from_urdf(combine_urdfs(urdfs, bases), locked=locked)
    model = probe.model
    q_guess = set_joint_values(model, probe.neutral(), _prefixed(config, "q_guess"), "q_guess")
    for i, (p, arm) in enumerate(zip(PREFIXES, config.arms, strict=True)):
        check_hand_frame(model, p, arm.hand, f"arm[{i}].hand")
    hands = [p + arm.hand for p, arm in zip(PREFIXES, config.arms, strict=True)]
    ob = config.object
    if ob.placement is None:
        obj = box_between_hands(model, q_guess, hands, ob.mass, ob.size)
    else:
        obj = RigidObject.box(ob.mass, ob.size, ob.placement, ob.grasps)
    targets = [obj.placement * g for g in obj.grasp_placements]
    names = [f"arm {i + 1}'s hand {arm.hand!r}" for i, arm in enumerate(config.arms)]
    grasp = solve_grasp(model, hands, targets, q_guess, probe.theta_idx_v, hand_names=names)
    theta = probe.theta_idx_v
    theta_names, servo = _servos(model, theta, config)
    armature = {name: float(a) for name, a in zip(theta_names, servo.armature, strict=True)}
    system = CooperativeSystem(
        list(urdfs),
        bases,
        [arm.hand for arm in config.arms],
        obj,
        grasp.q,
        armature=armature,
        gravity=config.gravity,
        locked=locked,
        joint_dynamics=config.joint_dynamics,
    )
    _scale_velocity_limits(system.model, theta, theta_names, config.arms)
    return Pair(config, urdfs, grasp, system, servo)


def _prefixed(config: PairConfig, key: str) -> dict[str, float]:
    """The arms' ``locked`` or ``q_guess`` joint values, by prefixed joint name [rad or m]."""
    return {
        p + n: v
        for p, arm in zip(PREFIXES, config.arms, strict=True)
        for n, v in getattr(arm, key).items()
    }


def _servos(model, theta, config: PairConfig) -> tuple[list[str], VelocityServo]:
    """The actuated joints' names in ``v`` order, and their servos from ``[servo]``."""
    joint_of_v = {model.joints[j].idx_v: model.names[j] for j in range(1, model.njoints)}
    theta_names = [joint_of_v[int(v)] for v in theta]
    n_arm = tuple(sum(name.startswith(p) for name in theta_names) for p in PREFIXES)
    arrays = {k: _servo_array(v, n_arm, k) for k, v in config.servo.items()}
    servo = VelocityServo(
        arrays["gear_ratio"], arrays["K_sp"], arrays["K_sv"], arrays["rotor_inertia"]
    )
    return theta_names, servo


def _scale_velocity_limits(model, theta, theta_names, arms) -> None:
    """Each arm's ``velocity_scale`` applied to its joints' URDF velocity limits (in place)."""
    limits = np.array(model.velocityLimit, dtype=float)
    for p, arm in zip(PREFIXES, arms, strict=True):
        if arm.velocity_scale != 1.0:
            for v, name in zip(theta, theta_names, strict=True):
                if name.startswith(p):
                    limits[int(v)] *= arm.velocity_scale
    model.velocityLimit = limits


def config_controller(config: PairConfig):
    """The ``controller=`` of a configuration's run: ``[task] controller``, with ``[qp]``'s options."""
    if config.qp_options:  # the QP law with the file's options
        return qp_factory(config.qp_options)
    return config.controller


def config_plant(config: PairConfig) -> tuple[str, object]:
    """``(plant, contact)`` of a configuration's run: ``[grasp] model`` chooses the plant.

    ``"rigid"``: the closed chain (``"nonlinear"``); ``"compliant"``: the
    compliant grasp with the file's contact parameters.
    """
    if config.grasp == "compliant":
        return "compliant", config.contact
    return "nonlinear", None


def run_pair(
    config: PairConfig | str | Path,
    out_dir: str | Path | None = None,
    law: str | None = None,
    progress: bool = False,
    **experiment_overrides,
) -> RunOutput:
    """Build the pair of ``config``, run its task, write the files to ``out_dir``.

    Args:
        config: A :class:`PairConfig` or the path of its file.
        out_dir: Output folder (created); ``None`` writes nothing.
        law: Override of the configuration's law.
        progress: Show a progress bar.
        **experiment_overrides: Override fields of the task's
            :class:`~flexarm.control.scenario.run.Experiment` (``duration=1.0``).
    """
    if not isinstance(config, PairConfig):
        config = load_config(config)
    pair = build_pair(config)
    law = law or config.law
    exp = replace(config.experiment, **experiment_overrides)
    controller = config_controller(config)
    plant, contact = config_plant(config)
    result = run_experiment(
        pair.system,
        law,
        exp,
        servo=pair.servo,
        progress=progress,
        controller=controller,
        plant=plant,
        contact=contact,
    )
    files = {} if out_dir is None else write_run_files(pair, result, exp, out_dir)
    return RunOutput(pair, result, files, summarize(pair.system, result, exp))


def write_run_files(pair: Pair, result, exp, out_dir: str | Path) -> dict[str, Path]:
    """``run.csv``, ``run.png``, the flexible URDFs, ``pair.urdf`` and ``playback.npz`` of a run.

    Args:
        pair: The pair.
        result: Its run (an ``ExperimentResult`` or a ``CompliantExperimentResult``).
        exp: The run's :class:`~flexarm.control.scenario.run.Experiment`.
        out_dir: Output folder (created).

    Returns:
        The written files by name.
    """
    from flexarm.control.outputs.fig8 import plot_fig8
    from flexarm.control.outputs.run_files import plot_run, write_run_csv

    config, law = pair.config, result.law
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {k: out / k for k in ("run.csv", "run.png", "pair.urdf", "playback.npz")}
    if config.layout == "paper":
        if hasattr(result, "contact"):
            from flexarm.control.scenario.compliant import write_compliant_csv

            write_compliant_csv(result, files["run.csv"])
        else:
            write_csv(result, files["run.csv"])
        plot_fig8({law: result}, files["run.png"], title=config.name)
    else:
        write_run_csv(pair.system, result, files["run.csv"])
        plot_run(pair.system, {law: result}, config.name, files["run.png"], exp.internal_wrench())
    for i, text in enumerate(pair.flexible_urdfs):
        files[f"arm{i + 1}_flex.urdf"] = out / f"arm{i + 1}_flex.urdf"
        files[f"arm{i + 1}_flex.urdf"].write_text(text)
    files["pair.urdf"].write_text(pair.system.urdf)
    write_playback(pair, result, files["playback.npz"])
    return files


def write_playback(pair: Pair, result: ExperimentResult, path: str | Path) -> None:
    """Save what ``flexarm view`` needs to play a run back (``.npz``)."""
    system = pair.system
    result = getattr(result, "base", result)  # a compliant run: its arms' record
    fm = system.fmodel
    arm = system.arms[0]
    hand = system.model.frames[arm.hand_frame].name
    package_dirs = sorted({str(Path(a.urdf).resolve().parent) for a in pair.config.arms})
    import cmeel

    package_dirs.append(str(Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix/share"))
    np.savez(
        path,
        t=result.t,
        q=result.configurations,
        e_idx_q=fm.e_idx_q,
        e_rest=fm.e_rest,
        object_size=np.asarray(system.object.size, float),
        transform_object_to_hand1=system.object.grasp_placements[0].inverse().homogeneous,
        hand1_frame=np.array(hand),
        locked_names=np.array(list(system.locked), dtype=str),
        locked_values=np.array(list(system.locked.values()), dtype=float),
        package_dirs=np.array(package_dirs),
        name=np.array(pair.config.name),
    )
