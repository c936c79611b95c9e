"""One way to name the arms, for every command: a pair configuration, one arm, or ADAM.

Every command that works on arms (``flexarm info``, ``modes``, ``validate``,
``sweep``) takes the same positional argument, resolved here once
(:func:`resolve_arms`) into a frozen :class:`NamedArms`:

* nothing: the built-in ADAM pair (each command's behaviour of before, its default);
* ``CONFIG.toml``: a pair configuration, as ``flexarm run`` takes it
  (:func:`~flexarm.control.config.loader.load_config`);
* ``URDF --spec SPEC [--posture joint=value,...]``: one arm, a rigid URDF and
  its flexible links, as ``flexarm make-flexible`` takes them, at a posture
  (joints not named: the URDF's neutral values).

A path may be relative to the working folder, ``flexarm:<folder>/<file>`` (flexarm's
own files) or ``example-robot-data:<path>``
(:func:`~flexarm.control.config.tables.resolve_path`). A positional argument ending
in ``.toml`` is a configuration, anything else a URDF. :func:`pair_arms` gives
each arm of a configuration as a :class:`~flexarm.one_arm.OneArm` at the
posture in which the built pair holds the object.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexarm.control.config.loader import PairConfig, load_config
from flexarm.control.config.tables import resolve_path
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import MAX_MAGNITUDE
from flexarm.joint_spec import load_arm_spec
from flexarm.one_arm import OneArm

__all__ = [
    "ARM_KINDS",
    "NamedArms",
    "override_links",
    "pair_arms",
    "parse_posture",
    "resolve_arms",
]

#: What a :class:`NamedArms` names: the built-in ADAM pair, a pair configuration, one arm.
ARM_KINDS = ("adam", "pair", "arm")


@dataclass(frozen=True)
class NamedArms:
    """What the arms argument of a command named.

    Attributes:
        kind: ``"adam"`` (nothing named), ``"pair"`` (a configuration) or ``"arm"`` (one arm).
        source: The configuration or URDF file (``None`` for ADAM).
        config: The parsed configuration (``kind == "pair"``).
        arm: The arm (``kind == "arm"``).
    """

    kind: str
    source: Path | None = None
    config: PairConfig | None = None
    arm: OneArm | None = None

    @property
    def label(self) -> str:
        """``"ADAM pair"``, the configuration's file name or the arm's label."""
        if self.kind == "adam":
            return "ADAM pair"
        return self.source.name if self.kind == "pair" else self.arm.label


def parse_posture(text: str | None, field: str = "--posture") -> dict[str, float]:
    """``joint=value,joint=value`` as ``{joint: value}`` [rad or m] (``None``: empty).

    Raises:
        InvalidInputError: an item without ``=``, an empty joint name, a value that
            is not a finite number of at most 1e12, or a joint named twice.
    """
    if text is None:
        return {}
    out: dict[str, float] = {}
    for item in str(text).split(","):
        name, eq, value = (s.strip() for s in item.partition("="))
        if not eq or not name:
            raise InvalidInputError(field, text, "joint=value,joint=value,... [rad or m]")
        try:
            x = float(value)
        except ValueError:
            raise InvalidInputError(f"{field} {name}", value, "a number [rad or m]") from None
        if not np.isfinite(x) or abs(x) > MAX_MAGNITUDE:
            raise InvalidInputError(f"{field} {name}", value, "a finite number [rad or m]")
        if name in out:
            raise InvalidInputError(field, text, "each joint named once", f"{name!r} twice")
        out[name] = x
    return out


def resolve_arms(
    target: str | Path | None = None,
    spec: str | Path | None = None,
    posture: str | dict | None = None,
    base_dir: str | Path = ".",
) -> NamedArms:
    """The arms a command was given: ADAM, a pair configuration or one arm.

    Args:
        target: ``None`` (ADAM), a configuration ``*.toml`` or a rigid URDF.
        spec: The flexible links of a URDF (a spec file, as ``make-flexible --spec``).
        posture: A URDF arm's posture, ``"joint=value,..."`` or ``{joint: value}`` [rad or m].
        base_dir: Folder relative paths start from.

    Raises:
        InvalidInputError: a URDF without ``--spec``; ``--spec`` or ``--posture``
            without a URDF (a configuration names its own links and holds the
            object at its own posture; ADAM has its own); a missing file; any
            error of the configuration or spec file (named by its field).
    """
    base = Path(base_dir)
    if target is None:
        for name, value in (("--spec", spec), ("--posture", posture)):
            if value is not None:
                raise InvalidInputError(
                    name, value, "a URDF to go with it (URDF --spec SPEC [--posture ...])"
                )
        return NamedArms("adam")
    target = str(target)
    if target.endswith(".toml"):
        for name, value in (("--spec", spec), ("--posture", posture)):
            if value is not None:
                raise InvalidInputError(
                    name,
                    value,
                    "nothing with a pair configuration (its [[arm]] tables name the links; "
                    "the pair holds the object at the grasp's posture)",
                )
        path = resolve_path(target, base, "CONFIG")
        return NamedArms("pair", path, config=load_config(path))
    if spec is None:
        raise InvalidInputError(
            "--spec",
            None,
            "a spec file with the URDF's flexible links (URDF --spec SPEC)",
            f"{target!r} is a URDF; a pair configuration ends in .toml",
        )
    urdf = resolve_path(target, base, "URDF")
    springs = load_arm_spec(resolve_path(str(spec), base, "--spec"))
    values = parse_posture(posture) if not isinstance(posture, dict) else posture
    arm = OneArm(urdf, springs.links, tuple(values.items()), label=urdf.name, joints=springs.joints)
    return NamedArms("arm", urdf, arm=arm)


def pair_arms(named: NamedArms, pair=None) -> tuple[OneArm, ...]:
    """Each arm of a pair configuration, at the posture in which the pair holds the object.

    Args:
        named: A :class:`NamedArms` of kind ``"pair"``.
        pair: Its built :class:`~flexarm.control.config.pair.Pair` (default: built here).

    Returns:
        One :class:`~flexarm.one_arm.OneArm` per ``[[arm]]`` with flexible links or
        joints (a rigid arm is left out), its posture the grasp solution's joint angles
        (``posture_name = "grasp"``), its locked joints the file's.

    Raises:
        InvalidInputError: neither arm has a flexible link.
    """
    from flexarm.control.config.pair import PREFIXES, build_pair

    if named.kind != "pair":
        raise InvalidInputError("CONFIG", named.kind, "a pair configuration")
    pair = build_pair(named.config) if pair is None else pair
    model, q = pair.system.model, pair.grasp.q
    theta = {int(v) for v in pair.system.fmodel.theta_idx_v}
    arms = []
    for i, (prefix, arm) in enumerate(zip(PREFIXES, named.config.arms, strict=True)):
        if not arm.links and not arm.joints:  # a rigid arm: nothing flexible to describe
            continue
        posture = {}
        for jid in range(1, model.njoints):
            joint, name = model.joints[jid], model.names[jid]
            if joint.idx_v in theta and name.startswith(prefix):
                qi = q[joint.idx_q : joint.idx_q + joint.nq]
                posture[name[len(prefix) :]] = (
                    float(qi[0]) if joint.nq == 1 else float(np.arctan2(qi[1], qi[0]))
                )
        arms.append(
            OneArm(
                arm.urdf,
                arm.links,
                tuple(posture.items()),
                tuple(arm.locked.items()),
                label=f"arm {i + 1} of {named.source.name}",
                posture_name="grasp",
                gravity=named.config.gravity,
                joints=arm.joints,
            )
        )
    if not arms:
        raise InvalidInputError(
            "CONFIG", str(named.source), "an arm with flexible links or joints (or a spec)"
        )
    return tuple(arms)


def override_links(
    config: PairConfig, model: str | None = None, segments: int | None = None
) -> PairConfig:
    """``config`` with every flexible link's ``model`` and ``segments`` replaced where given.

    The ``--model`` and ``--segments`` of a command on a configuration; ``None``
    keeps each link's own.

    Raises:
        InvalidSpecError: a link cannot take the model (rod data missing, ...).
    """
    over = {k: v for k, v in (("model", model), ("segments", segments)) if v is not None}
    if not over:
        return config
    arms = tuple(
        dataclasses.replace(arm, links=tuple(dataclasses.replace(s, **over) for s in arm.links))
        for arm in config.arms
    )
    return dataclasses.replace(config, arms=arms)
