"""The keys of a pair configuration by dotted name: what ``flexarm sweep CONFIG --grid`` varies.

A key names one value of the configuration file:

* a table's value by its path: ``task.K_hp``, ``servo.K_sv``, ``qp.position_gain``,
  ``grasp.friction_coefficient``, ``object.mass``; a list's element by its index,
  ``task.internal_force[0]``, ``object.grasp[1].xyz[2]``;
* one arm's value by the arm's index, as the loader names it:
  ``arm[0].velocity_scale``, ``arm[1].q_guess.panda_joint2``;
* an arm's flexible link or joint (any named table of the arm: ``[[arm.link]]`` by
  its ``link``, ``[[arm.joint]]`` by its ``joint``) by its **name**: ``arm[0].panda_link4.EI`` (the link ``panda_link4`` of arm 0, its
  ``[[arm.link]]`` table or its spec file's ``[[link]]``), and ``arm.panda_link4.EI``:
  that link of **every** arm that has it (the two arms of a pair are usually
  the same arm); ``arm.velocity_scale`` likewise;
* today's grid names of the ADAM sweep: an :class:`~flexarm.control.Experiment`
  field (``K_hp``) is ``task.K_hp``, ``object_mass`` is ``object.mass``, and
  ``stiffness_scale`` multiplies every flexible link's ``EI``, ``EI_y``,
  ``EI_z`` and ``GJ`` in both arms.

Beyond the values the file writes, the keys the parser would accept in a table
the file has are keys too: every numeric :class:`~flexarm.control.Experiment`
field under ``task``, every numeric :class:`~flexarm.spec.FlexibleLinkSpec` field
(and ``EI``) of a link and :class:`~flexarm.joint_spec.FlexibleJointSpec` field of a joint
(``arm.panda_joint2.stiffness``), the numeric contact parameters of a compliant
``[grasp]`` and the numeric ``[qp]`` options of ``controller = "qp"``. A link's
``EI`` replaces its ``EI_y``/``EI_z`` and the other way round.

:func:`configuration_keys` lists them (:class:`ConfigKey`); :func:`check_key`
refuses a key the configuration does not have (naming the closest,
:mod:`difflib`) or one that is no number; :func:`with_values` returns the file's
data with values replaced, for :func:`~flexarm.control.config.loader.parse_config`
to validate as it validates the file.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from flexarm.contact.patch import ContactParameters
from flexarm.control.config.qp_table import QP_KEYS
from flexarm.control.config.tables import resolve_path
from flexarm.control.sweep.grid import EXPERIMENT_NAMES
from flexarm.exceptions import InvalidInputError
from flexarm.input_files import field_error
from flexarm.joint_spec import FlexibleJointSpec
from flexarm.spec import FlexibleLinkSpec
from flexarm.toml_file import read_toml

__all__ = [
    "ALIASES",
    "SCALE_KEY",
    "ConfigKey",
    "check_key",
    "configuration_keys",
    "inline_specs",
    "refuse_dotted",
    "with_values",
]

#: Today's grid names that name a key of a configuration.
ALIASES = {**{n: f"task.{n}" for n in EXPERIMENT_NAMES}, "object_mass": "object.mass"}
#: The grid name that scales every link's stiffness.
SCALE_KEY = "stiffness_scale"
#: A flexible link's stiffness fields (what ``stiffness_scale`` multiplies).
STIFFNESS_FIELDS = ("EI", "EI_y", "EI_z", "GJ")
#: Numeric fields of a link table (and ``EI``).
LINK_FIELDS = (
    "EI",
    *(
        f.name
        for f in dataclasses.fields(FlexibleLinkSpec)
        if f.name not in ("link", "axes", "tip", "model", "torsion")
    ),
)
#: Numeric fields of a flexible joint's table (``[[arm.joint]]``, :mod:`flexarm.joint_spec`).
JOINT_FIELDS = tuple(f.name for f in dataclasses.fields(FlexibleJointSpec) if f.name != "joint")
_CONTACT_FIELDS = tuple(
    f.name for f in dataclasses.fields(ContactParameters) if f.name != "friction_model"
)
_QP_NUMBERS = tuple(k for k in QP_KEYS if k not in ("effort_limits", "retime"))
#: Why a key of a table the configuration lacks is not one of its keys.
_ABSENT_TABLES = {
    "grasp": "the contact parameters are keys of a compliant grasp only ([grasp] model = "
    "'compliant'); this configuration's grasp is rigid",
    "qp": "the [qp] options are keys of the QP law only ([task] controller = 'qp')",
}
#: Keys of an entry table that name it.
_NAME_KEYS = ("link", "joint", "name")


@dataclass(frozen=True)
class ConfigKey:
    """One key of a configuration.

    Attributes:
        name: Its dotted name.
        value: Its value in the file (of the first arm for ``arm.*``; ``None``: not
            written, the parser's default).
        numeric: Whether a grid may vary it (a number, not a switch, text, list or table).
        targets: Where it lives in the data of :func:`inline_specs`: paths of keys
            and indices from the top (several for ``arm.*``).
    """

    name: str
    value: object
    numeric: bool
    targets: tuple[tuple, ...]


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _leaves(value, name: str, path: tuple, out: dict) -> None:
    """Every value under ``value`` by dotted name (lists by index too)."""
    out[name] = (value, path)
    if isinstance(value, Mapping):
        for k, v in value.items():
            _leaves(v, f"{name}.{k}" if name else str(k), (*path, k), out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _leaves(v, f"{name}[{i}]", (*path, i), out)


def _spec_entries(arm: Mapping, base_dir: Path, field: str) -> dict:
    """A spec file's tables as the arm's own: ``link`` (file defaults merged) and any other list."""
    path = resolve_path(arm["spec"], base_dir, f"{field}.spec")
    data = read_toml(path, field_error(f"{field}.spec", path, "a TOML spec file"))
    defaults = {k: data[k] for k in ("model", "segments", "torsion") if k in data}
    out = {k: v for k, v in data.items() if isinstance(v, list)}
    out["link"] = [{**defaults, **e} for e in data.get("link", [])]
    return out


def inline_specs(data: Mapping, base_dir: str | Path = ".", arms=None) -> dict:
    """A deep copy of ``data`` with the spec files of ``arms`` (default: all) inline.

    Raises:
        InvalidInputError: a spec file that cannot be read (``arm[i].spec``).
    """
    out = copy.deepcopy(dict(data))
    for i, arm in enumerate(out.get("arm", []) or []):
        if isinstance(arm, dict) and "spec" in arm and (arms is None or i in arms):
            entries = _spec_entries(arm, Path(base_dir), f"arm[{i}]")
            del arm["spec"]
            arm.update(entries)
    return out


def _entries(arm: Mapping):
    """``(list key, index, name, table)`` of each named table of an arm (links, joints, ...)."""
    for key, value in arm.items():
        if isinstance(value, list):
            for j, entry in enumerate(value):
                if isinstance(entry, Mapping):
                    name = next((entry[k] for k in _NAME_KEYS if k in entry), None)
                    if isinstance(name, str):
                        yield key, j, name, entry


def _arm_keys(arm: Mapping, i: int) -> dict:
    """``{name: (value, path)}`` of one arm: its own values and its named tables' fields."""
    found: dict = {}
    for k, v in arm.items():
        if not (isinstance(v, list) and v and all(isinstance(e, Mapping) for e in v)):
            _leaves(v, k, ("arm", i, k), found)
    for key, j, name, entry in _entries(arm):
        fields = dict.fromkeys(entry)
        fields.update(dict.fromkeys({"link": LINK_FIELDS, "joint": JOINT_FIELDS}.get(key, ())))
        for field in fields:
            if field not in _NAME_KEYS and f"{name}.{field}" not in found:
                value = entry.get(field)
                found[f"{name}.{field}"] = (value, ("arm", i, key, j, field))
                if isinstance(value, Mapping | list):
                    _leaves(value, f"{name}.{field}", ("arm", i, key, j, field), found)
    return found


def _optional(data: Mapping) -> dict:
    """The keys the parser accepts in the tables the file has, with their paths."""
    out = {f"task.{n}": ("task", n) for n in EXPERIMENT_NAMES}
    grasp = data.get("grasp")
    if isinstance(grasp, Mapping) and grasp.get("model") == "compliant":
        out.update({f"grasp.{n}": ("grasp", n) for n in _CONTACT_FIELDS})
    task = data.get("task")
    if isinstance(task, Mapping) and task.get("controller") == "qp":
        out.update({f"qp.{n}": ("qp", n) for n in _QP_NUMBERS})
    return out


def configuration_keys(data: Mapping, base_dir: str | Path = ".") -> dict[str, ConfigKey]:
    """Every key of a configuration's data (module docstring), by dotted name."""
    view = inline_specs(data, base_dir)
    found: dict = {}
    for k, v in view.items():
        if k != "arm":
            _leaves(v, str(k), (k,), found)
    keys = {n: ConfigKey(n, v, _is_number(v), (p,)) for n, (v, p) in found.items()}
    for name, path in _optional(view).items():
        keys.setdefault(name, ConfigKey(name, None, True, (path,)))
    collective: dict[str, list] = {}
    for i, arm in enumerate(view.get("arm", []) or []):
        if not isinstance(arm, Mapping):
            continue
        for name, (value, path) in _arm_keys(arm, i).items():
            numeric = _is_number(value) or (
                value is None and path[-1] in (*LINK_FIELDS, *JOINT_FIELDS)
            )
            keys[f"arm[{i}].{name}"] = ConfigKey(f"arm[{i}].{name}", value, numeric, (path,))
            collective.setdefault(name, []).append(keys[f"arm[{i}].{name}"])
    for name, members in collective.items():
        keys[f"arm.{name}"] = ConfigKey(
            f"arm.{name}",
            members[0].value,
            all(m.numeric for m in members),
            tuple(m.targets[0] for m in members),
        )
    return keys


def _describe(value) -> str:
    if isinstance(value, bool):
        return "a switch"
    if isinstance(value, str):
        return "text"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return type(value).__name__


def check_key(name: str, keys: Mapping[str, ConfigKey]) -> str:
    """The dotted key a grid name stands for, after checking the configuration has it.

    Raises:
        InvalidInputError: (field ``grid``) a key the configuration does not have,
            with the closest keys it has; or a key that is no number.
    """
    key = ALIASES.get(name, name)
    if name == SCALE_KEY:
        return name
    if key not in keys:
        table = key.partition(".")[0]
        if table in _ABSENT_TABLES and not any(k.startswith(f"{table}.") for k in keys):
            raise InvalidInputError(
                "grid", name, "a key of the configuration", _ABSENT_TABLES[table]
            )
        close = difflib.get_close_matches(key, list(keys), n=5, cutoff=0.6)
        numeric = [k for k in keys if keys[k].numeric]
        hint = ", ".join(close or numeric[:12]) + ("" if close or len(numeric) <= 12 else ", ...")
        raise InvalidInputError(
            "grid",
            name,
            "a key of the configuration (TABLE.KEY, arm[i].KEY, arm.LINK.FIELD)",
            ("closest: " if close else "its numeric keys: ") + hint,
        )
    found = keys[key]
    if not found.numeric:
        detail = f"{key} is {_describe(found.value)}"
        if isinstance(found.value, list) and found.value and _is_number(found.value[0]):
            detail += f"; its elements are {key}[0] ... {key}[{len(found.value) - 1}]"
        raise InvalidInputError("grid", name, "a numeric key (a grid varies numbers)", detail)
    return key


def _set(data: dict, path: tuple, value) -> None:
    """Set ``value`` at ``path``, creating missing tables (a link's ``EI`` and ``EI_y``/``EI_z``
    replace each other)."""
    node = data
    for step in path[:-1]:
        if isinstance(node, dict) and step not in node:
            node[step] = {}
        node = node[step]
    field = path[-1]
    old = node.get(field) if isinstance(node, dict) else node[field]
    if (isinstance(old, int) and not isinstance(old, bool)) or field == "segments":
        if float(value).is_integer():
            value = int(value)
    if isinstance(node, dict) and field == "EI":
        node.pop("EI_y", None)
        node.pop("EI_z", None)
    elif isinstance(node, dict) and field in ("EI_y", "EI_z") and "EI" in node:
        ei = node.pop("EI")
        node.setdefault("EI_y", ei)
        node.setdefault("EI_z", ei)
    node[field] = value


def _scale_stiffness(data: dict, factor: float) -> None:
    for arm in data.get("arm", []) or []:
        for _, _, _, entry in _entries(arm):
            for field in STIFFNESS_FIELDS:
                if _is_number(entry.get(field)) and "length" in entry:  # a link table
                    entry[field] = entry[field] * factor


def with_values(
    data: Mapping, values: Mapping[str, float], keys: Mapping[str, ConfigKey], base_dir="."
) -> dict:
    """``data`` with each checked key of ``values`` (:func:`check_key`) set to its value.

    The spec files of the arms whose links change are written inline (their
    ``spec`` replaced by the file's ``[[link]]`` tables); everything else stays as
    the file has it.

    Args:
        data: The configuration file's parsed TOML.
        values: ``{key: value}``; keys as :func:`check_key` returns them.
        keys: :func:`configuration_keys` of ``data``.
        base_dir: The configuration's folder (relative spec paths).
    """
    arms = set()
    for name in values:
        if name == SCALE_KEY:
            arms |= set(range(len(data.get("arm", []) or [])))
        else:
            arms |= {p[1] for p in keys[name].targets if p[0] == "arm" and len(p) > 3}
    out = inline_specs(data, base_dir, arms)
    for name, value in values.items():
        if name == SCALE_KEY:
            _scale_stiffness(out, float(value))
            continue
        for path in keys[name].targets:
            _set(out, path, value)
    return out


def refuse_dotted(grid, names_of_adam=()) -> None:
    """Refuse a configuration's key (``task.K_hp``) in a grid of the ADAM pair, saying how.

    Args:
        grid: The ADAM sweep's grid, as :func:`~flexarm.control.sweep.run_sweep` takes it.
        names_of_adam: The ADAM sweep's own names (some hold a dot: ``joint2.stiffness``).
    """
    if isinstance(grid, Mapping) or hasattr(grid, "names"):
        names = list(grid.names if hasattr(grid, "names") else grid)
    elif isinstance(grid, list | tuple):
        names = [str(a).partition("=")[0].strip() for a in grid]
    else:
        return
    for name in names:
        if "." in str(name) and name not in names_of_adam:
            raise InvalidInputError(
                "grid",
                name,
                "a name of the ADAM sweep (K_hp, object_mass, stiffness_scale, ...)",
                "a dotted key names a value of a configuration: sweep one, e.g. "
                "flexarm sweep flexarm:examples/adam_pair.toml --grid task.K_hp=0.2,0.4",
            )
