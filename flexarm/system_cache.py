"""What depends only on a cooperative system, computed once per system.

A run's set-up asks the same questions of its system at every
:func:`~flexarm.control.run_experiment`: the held statics at ``q0``, the springs'
highest frequency, the model's binary archive for the kernel, the joints' layout and
limits. :func:`system_memo` answers each once per system and keeps the answer as long
as the system lives.

**The key.** Entries hang off the system itself (a :class:`weakref.WeakKeyDictionary`,
by identity): a system that dies takes its entries with it, and a new system (even
one at the same address) starts empty, never another's. Within a system, the key
names the question and every input it reads beyond the system (a configuration as its
bytes, a tolerance), so another ``q`` is another entry.

**What is assumed.** The joints and frames of a system's model (its tree and its
placements) are not changed once it is built (flexarm never changes them). What is
edited in place in practice is part of the key of every answer that reads it:
``q0`` (its bytes), the joint limits (a configuration scales its velocity limits; a
test moves a position limit), the armature, the gravity, the springs' matrices and
the bodies' inertias (a payload set on ``model.inertias``, as
:meth:`flexarm.identify.arm_model.ArmModel.set_payload` does on its own model). The
answers that read the dynamics (statics, spring frequency, the kernel's arguments) key
on one :func:`dynamics_key` of all of them, so that none of them can miss one. An
entry's arrays are read-only; a caller that hands one on copies it.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np

__all__ = ["MAX_ENTRIES", "clear_system_memo", "dynamics_key", "system_memo"]

#: Most entries kept per system; beyond, its entries start over (a loop over many
#: configurations of one system does not grow the memo without bound).
MAX_ENTRIES = 64

T = TypeVar("T")

_MEMO: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def system_memo(system, key: Hashable, compute: Callable[[], T]) -> T:
    """``compute()`` once per ``(system, key)``; later calls return the same object.

    Args:
        system: The system the answer belongs to (held weakly, by identity).
        key: The question and its inputs beyond the system (hashable; arrays as bytes).
        compute: Computes the answer (an exception is raised and nothing is kept).
    """
    entries = _MEMO.get(system)
    if entries is None:
        entries = _MEMO[system] = {}
    try:
        return entries[key]
    except KeyError:
        pass
    value = compute()
    if len(entries) >= MAX_ENTRIES:
        entries.clear()
    entries[key] = value
    return value


def clear_system_memo(system=None) -> None:
    """Forget the answers of ``system`` (``None``: of every system)."""
    if system is None:
        _MEMO.clear()
    else:
        _MEMO.pop(system, None)


def dynamics_key(system) -> tuple[bytes, ...]:
    """What of a system's dynamics may be edited in place, as bytes: a memo's key.

    The bodies' inertias (mass, first moments, inertia tensor), the armature, the
    gravity, and the springs' stiffness, damping and rest deflections. Part of the key
    of every answer that reads the dynamics, so that an input edited in place is
    asked afresh (~15 us: the inertias are read body by body, through ``tolist``'s
    references to the model's own, not a copy of each).
    """
    model, fm = system.model, system.fmodel
    inertias = np.array([inertia.toDynamicParameters() for inertia in model.inertias.tolist()])
    edited = (inertias, model.armature, model.gravity.linear, fm.K, fm.C, fm.e_rest)
    return tuple(np.asarray(a).tobytes() for a in edited)
