"""A configuration's ``[qp]`` table: the QP law's options from a file.

With ``[task] controller = "qp"`` a configuration may carry

.. code-block:: toml

    [qp]
    position_gain = 0.02     # k_p in (0, 1] [-]: how gently a joint nears its position limit
    velocity_margin = 0.15   # fraction of the velocity limit kept free [-]
    position_margin = 0.05   # kept from each position limit [rad or m]
    posture_weight = 0.01    # null-space weight relative to sigma_1^2 [-]
    internal_weight = 100.0  # internal task rows' weight against the absolute ones [-]
    effort_limits = false    # bound the servo torque by the URDF effort limits
    retime = false           # slow the plan ahead of the velocity limits (control/laws/retiming.py)

:func:`parse_qp_options` checks the keys and their types when the file is
read; :func:`qp_law_options` turns them into the QP law's arguments: the limit
keys (``position_gain``, ``velocity_margin``, ``position_margin``,
``effort_limits``) into its ``limits`` list
(:func:`~flexarm.control.laws.limits.default_limits`), the others
(:class:`~flexarm.control.laws.qp_law.QPHybridController`'s keyword arguments)
as they are. :func:`qp_factory` builds the law, and a value the law or a limit
refuses is reported as the user wrote it (``qp.position_gain``).
"""

from __future__ import annotations

from collections.abc import Mapping

from flexarm.control.scenario.experiment_checks import prefixed
from flexarm.exceptions import InvalidInputError

__all__ = ["LIMIT_KEYS", "QP_KEYS", "parse_qp_options", "qp_factory", "qp_law_options"]

#: Keys of ``[qp]`` and whether each is a switch (else a number).
_KINDS = {
    "position_gain": "number",
    "velocity_margin": "number",
    "position_margin": "number",
    "posture_weight": "number",
    "internal_weight": "number",
    "effort_limits": "switch",
    "retime": "switch",
}
QP_KEYS = tuple(_KINDS)
#: Keys that are the limits' parameters (:func:`~flexarm.control.laws.limits.default_limits`).
LIMIT_KEYS = ("velocity_margin", "position_margin", "position_gain", "effort_limits")


def parse_qp_options(data, controller) -> dict:
    """The ``[qp]`` table as keyword arguments of the QP law (types checked).

    Args:
        data: The parsed table (``{}`` when absent).
        controller: ``[task] controller`` (the table needs ``"qp"``).

    Raises:
        InvalidInputError: not a table, an unknown key, a value of the wrong
            type, or a ``[qp]`` table without ``controller = "qp"`` (field ``qp``).
    """
    if not isinstance(data, Mapping):
        raise InvalidInputError("qp", data, "a [qp] table")
    if data and controller != "qp":
        raise InvalidInputError(
            "qp",
            dict(data),
            'no [qp] table, or [task] controller = "qp"',
            f"controller = {controller!r}",
        )
    out = {}
    for key, value in data.items():
        if key not in _KINDS:
            raise InvalidInputError(f"qp.{key}", value, f"one of the keys {', '.join(QP_KEYS)}")
        if _KINDS[key] == "switch":
            if not isinstance(value, bool):
                raise InvalidInputError(f"qp.{key}", value, "true or false")
        elif isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(f"qp.{key}", value, "a number")
        out[key] = value if isinstance(value, bool) else float(value)
    return out


def qp_law_options(options: Mapping) -> dict:
    """``[qp]`` options as the QP law's keyword arguments: the limit keys as its ``limits``.

    Raises:
        InvalidInputError: a limit's value it refuses (field as the key, e.g.
            ``position_gain``; :func:`qp_factory` prefixes ``qp.``).
    """
    from flexarm.control.laws.limits import default_limits

    keys = {k: options[k] for k in LIMIT_KEYS if k in options}
    out = {k: v for k, v in options.items() if k not in LIMIT_KEYS}
    if "limits" in options:  # the law's own list, from Python
        if keys:
            raise InvalidInputError("limits", options["limits"], f"no limit keys {tuple(keys)}")
        return out
    out["limits"] = default_limits(**keys)
    return out


def qp_factory(options: Mapping):
    """A controller factory ``f(system, servo_gain, experiment, law)``: the QP law with ``options``."""
    options = dict(options)

    def factory(system, servo_gain, experiment, law):
        from flexarm.control.laws.qp_law import QPHybridController

        try:
            return QPHybridController.from_experiment(
                system, servo_gain, experiment, law, **qp_law_options(options)
            )
        except InvalidInputError as exc:
            raise prefixed(exc, "qp") from exc

    return factory
