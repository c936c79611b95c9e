"""Controllers by name: the ``controller=`` of :func:`~flexarm.control.run_experiment` and ``[task]``.

:func:`make_controller` turns what a user gives into a control law of
:mod:`flexarm.control.laws.interface`:

* a law object (anything with ``command(sample)`` and ``control_period``): used as is;
* a factory ``f(system, servo_gain, experiment, law)`` returning one;
* a name of :data:`CONTROLLERS` (``"hybrid"``: the symmetric hybrid law of
  eqs. 27-29 with the law ``"paper"`` or ``"integral"``; ``"qp"``: the same task
  with the joint limits solved in a ProxSuite QP, :mod:`flexarm.control.laws.qp_law`);
* ``"package.module:factory"``: a factory imported by its path (how a
  configuration file names the user's own law).
"""

from __future__ import annotations

import importlib

import numpy as np

from flexarm.control.laws.interface import check_law
from flexarm.exceptions import FlexarmError, InvalidInputError

__all__ = ["CONTROLLERS", "make_controller"]


def _hybrid(system, servo_gain, experiment, law):
    return experiment.controller(system, servo_gain, law)


def _qp(system, servo_gain, experiment, law):
    from flexarm.control.laws.qp_law import QPHybridController

    return QPHybridController.from_experiment(system, servo_gain, experiment, law)


#: Built-in controllers by name: factories ``f(system, servo_gain, experiment, law)``.
CONTROLLERS = {"hybrid": _hybrid, "qp": _qp}


def _import_factory(spec: str):
    module, _, attr = spec.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # not found, "a..b:c", or the module's own error at import
        raise InvalidInputError(
            "controller", spec, "an importable 'package.module:factory'", str(exc)
        ) from exc
    return obj


_FACTORY = "a factory f(system, servo_gain, experiment, law) returning a control law"


def _call_factory(spec, factory, *args):
    """``factory(*args)``; its own exception (``math:sqrt``, a wrong signature) names ``controller``."""
    try:
        made = factory(*args)
    except FlexarmError:
        raise
    except Exception as exc:
        raise InvalidInputError(
            "controller", spec, _FACTORY, f"calling it raised {type(exc).__name__}: {exc}"
        ) from exc
    if not callable(getattr(made, "command", None)):
        raise InvalidInputError(
            "controller", spec, _FACTORY, f"it returned {type(made).__name__}, not a law"
        )
    return made


def make_controller(spec, system, servo_gain, experiment, law: str = "paper"):
    """The control law ``spec`` names (see the module docstring).

    Args:
        spec: A law, a factory, a name of :data:`CONTROLLERS` or ``"module:factory"``.
        system: The cooperative system.
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
        experiment: The :class:`~flexarm.control.scenario.run.Experiment`.
        law: ``"paper"`` or ``"integral"`` (the hybrid laws' force law).

    Raises:
        InvalidInputError: an unknown name, an import that fails, a law
            without ``command`` or with a ``control_period`` other than the
            experiment's (field ``controller``).
    """
    obj = spec
    if isinstance(spec, str):
        if spec in CONTROLLERS:
            obj = CONTROLLERS[spec]
        elif ":" in spec:
            obj = _import_factory(spec)
        else:
            raise InvalidInputError(
                "controller", spec, f"one of {tuple(CONTROLLERS)} or 'package.module:factory'"
            )
    if not callable(getattr(obj, "command", None)):
        if not callable(obj):
            raise InvalidInputError("controller", spec, "a control law, a factory or a name")
        obj = _call_factory(spec, obj, system, np.asarray(servo_gain, dtype=float), experiment, law)
    check_law(obj)
    if abs(obj.control_period - experiment.control_period) > 1e-12 * experiment.control_period:
        raise InvalidInputError(
            "controller.control_period",
            obj.control_period,
            f"the experiment's control_period ({experiment.control_period} s)",
        )
    return obj
