"""Which physics path runs: the compiled kernel, or the Python reference.

The Python code stays the reference. ``kernel=`` of
:func:`flexarm.simulation.simulate` and :func:`flexarm.control.run_experiment`,
or the environment variable ``FLEXARM_KERNEL``, selects: ``"python"`` the
Python path, ``"compiled"`` the kernel (an error if it is not built), ``"auto"``
(default) the kernel when it is available. If the extension did not build or
was compiled against another Pinocchio than the one running, importing this
module (or :mod:`flexarm.kernel`, which re-exports these names) warns
(:class:`KernelUnavailableWarning`) and ``"auto"`` runs Python.
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING

import pinocchio as pin  # first: loads libpinocchio_default for the extension

from .exceptions import FlexarmError, InvalidInputError

if TYPE_CHECKING:
    from .cooperative import CooperativeSystem

__all__ = [
    "AVAILABLE",
    "KERNEL_ENV",
    "UNAVAILABLE_REASON",
    "KernelUnavailableError",
    "KernelUnavailableWarning",
    "unsupported",
    "use_kernel",
]

#: Environment variable selecting the path: ``python``, ``compiled`` or ``auto``.
KERNEL_ENV = "FLEXARM_KERNEL"
_CHOICES = ("auto", "compiled", "python")


class KernelUnavailableError(FlexarmError):
    """The compiled kernel was asked for but is not usable (see :data:`UNAVAILABLE_REASON`)."""


class KernelUnavailableWarning(UserWarning):
    """Importing flexarm.kernel found no usable compiled kernel; the Python path runs."""


def _load():
    try:
        from . import _kernel
    except ImportError as exc:
        return None, f"flexarm._kernel is not built or does not load ({exc})"
    if _kernel.PINOCCHIO_VERSION != pin.__version__:
        return None, (
            f"flexarm._kernel was compiled against Pinocchio {_kernel.PINOCCHIO_VERSION} "
            f"but Pinocchio {pin.__version__} is running; reinstall flexarm"
        )
    return _kernel, ""


_ext, UNAVAILABLE_REASON = _load()
#: Whether the compiled kernel is usable here.
AVAILABLE = _ext is not None
if not AVAILABLE and os.environ.get(KERNEL_ENV, "").strip().lower() != "python":
    warnings.warn(
        f"flexarm's compiled kernel is unavailable: {UNAVAILABLE_REASON}. flexarm runs its "
        f"Python path (same results, about 10x slower); set {KERNEL_ENV}=python to choose it "
        "and silence this warning, or reinstall with a C++17 compiler (pip install -e .).",
        KernelUnavailableWarning,
        stacklevel=2,
    )


def unsupported(system: CooperativeSystem) -> str:
    """Why the kernel cannot run ``system`` (``""`` if it can).

    It covers every system of :class:`~flexarm.cooperative.CooperativeSystem`:
    rigid grasps (any constrained directions), every link model (prismatic or
    revolute, coupled or not, implicit springs) and URDF joint damping and
    friction (:mod:`flexarm.joint_dynamics`, implicit as in
    :class:`~flexarm.integrator.SemiImplicitEuler`). The compliant grasp is
    another plant with its own integrator
    (:class:`flexarm.contact.CompliantEuler`); it runs on the Python path.
    """
    return ""


def use_kernel(kernel: bool | str | None = None, system: CooperativeSystem | None = None) -> bool:
    """Whether to run the compiled kernel.

    Args:
        kernel: ``"python"`` / ``False``, ``"compiled"`` / ``True``, ``"auto"``, or
            ``None`` to read :data:`KERNEL_ENV` (default ``"auto"``).
        system: The system to run; ``"auto"`` runs Python for one the kernel
            does not cover (:func:`unsupported`).

    Raises:
        InvalidInputError: an unknown choice.
        KernelUnavailableError: ``"compiled"`` asked for where it is unavailable,
            or for a system it does not cover.
    """
    field = "kernel"
    if kernel is None:
        field, kernel = KERNEL_ENV, os.environ.get(KERNEL_ENV, "").strip().lower() or "auto"
    if kernel is True or kernel is False:
        kernel = "compiled" if kernel else "python"
    if kernel not in _CHOICES:
        raise InvalidInputError(field, kernel, f"one of {_CHOICES} (or a bool)")
    if kernel == "python":
        return False
    if kernel == "compiled" and not AVAILABLE:
        raise KernelUnavailableError(
            f"the compiled kernel was asked for ({field}='compiled') but {UNAVAILABLE_REASON}; "
            f"use {field}='python'"
        )
    why = unsupported(system) if system is not None and AVAILABLE else ""
    if why and kernel == "compiled":
        raise KernelUnavailableError(f"the compiled kernel cannot run this system: {why}")
    return AVAILABLE and not why
