"""Terms of the hybrid law: what each adds to the command, and when (not in the paper).

The symmetric hybrid law of :mod:`flexarm.control.laws.hybrid` is eqs. (27)-(29)
and nothing else; every further feature is a :class:`Term` in its ``terms``
list, as pink and mink add tasks to a list. A term declares in :attr:`Term.kinds`
which of four contributions it makes:

* ``"task_rate"``: a task velocity [m/s, rad/s] added to :math:`S K_{zp} e_z`
  before :math:`J_{D\\theta}^{+}` maps it (velocity feed-forward
  :math:`S\\dot z_d`, the :math:`K_{zi}` integral);
* ``"joint_rate"``: a joint rate [rad/s] added to the command, meant to lie in the
  null space of :math:`J_{D\\theta}` (the posture task);
* ``"sample_torque"``: a torque [N m] at the sampled configuration, applied from
  the sample on and seen by that sample's wrist sensors (the law's
  ``sample_torque`` hook of :mod:`flexarm.control.laws.interface`: gravity
  compensation);
* ``"feedforward_torque"``: a torque [N m] held with the command over the next
  period (friction and inertia feed-forward),

so that, with :math:`r_i` the task rates, :math:`n_i` the joint rates and
:math:`\\tau_i` the torques of the terms in list order,

.. math::

    \\dot\\theta_c = J_{D\\theta}^{+}(S K_{zp} e_z + r_1 + r_2 + \\dots)
    + \\dot\\theta_h + (n_1 + n_2 + \\dots), \\qquad
    \\tau_{ff} = \\tau_1 + \\tau_2 + \\dots

Each sum is formed left to right in list order, the task rates onto
:math:`S K_{zp} e_z`; a term that returns ``None`` adds nothing. A term also says
whether it :attr:`~Term.needs_state` (the loop then gives the sampled
:class:`~flexarm.state.SystemState`), whether it is :attr:`~Term.active` (an
inactive term is left out: nothing is computed for it) and what :meth:`~Term.reset`
forgets before a run. The law calls :meth:`~Term.setup` once, at its construction,
with its fixed data (:class:`LawSetup`); a term belongs to one law.

*Decisions.* flexarm's own terms keep plain data (gain arrays, flags, the URDF's
joint dynamics) formed at setup, so that a later compiled law can be handed
them; their contributions are marked with
:func:`~flexarm.control.laws.interface.trusted_output` and are not checked per
sample. A user's term's contributions are checked (finite, of the right size;
an :class:`~flexarm.exceptions.InvalidInputError` naming ``terms[i].<kind>``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import as_finite_vector
from flexarm.state import SystemState

__all__ = ["TERM_KINDS", "FeedforwardStep", "LawSetup", "TaskStep", "Term", "TermList"]

#: The contributions a term may declare (:attr:`Term.kinds`).
TERM_KINDS = ("task_rate", "joint_rate", "sample_torque", "feedforward_torque")


class LawSetup(NamedTuple):
    """The law's fixed data, given to :meth:`Term.setup`.

    Attributes:
        system: The cooperative system.
        selection: Diagonal of :math:`S` ``(12,)`` (1 position-, 0 force-controlled).
        control_period: :math:`T_s` [s].
        servo_gain: :math:`\\Lambda` ``(n_theta,)`` [N m s/rad].
    """

    system: CooperativeSystem
    selection: np.ndarray
    control_period: float
    servo_gain: np.ndarray


class TaskStep(NamedTuple):
    """What a ``task_rate`` or ``joint_rate`` term is given at a sample.

    Attributes:
        law: The law evaluating the term.
        z_error: :math:`e_z = z_d - z` (rotation-vector orientation error) [m, rad].
        h_error: :math:`e_h = h_d - h` [N, N m].
        z_desired_velocity: :math:`\\dot z_d` ``(12,)`` [m/s, rad/s], or ``None``.
        task_jacobian: :math:`J_{D\\theta}` ``(12, n_theta)`` (eq. 30).
        state: The sampled state (``None`` when the caller gave none).
        sample: The :class:`~flexarm.control.laws.interface.ControlSample`
            (``None`` outside the scenario loop: ``update``, ``update_measured``).
    """

    law: Any
    z_error: np.ndarray
    h_error: np.ndarray
    z_desired_velocity: np.ndarray | None
    task_jacobian: np.ndarray
    state: SystemState | None
    sample: Any


class FeedforwardStep(NamedTuple):
    """What a ``feedforward_torque`` term is given at a sample.

    Attributes:
        law: The law evaluating the term.
        sample: The control sample (``None`` outside the scenario loop).
        command: The joint command :math:`\\dot\\theta_c` of the sample [rad/s].
        unconstrained: The pseudo-inverse law's command :math:`c` [rad/s] (the
            command itself, except in the QP law).
        motion: The commanded motion, the command less its force part [rad/s]:
            :math:`\\dot\\theta_z + n` in the hybrid law, :math:`x - \\dot\\theta_h`
            in the QP law.
    """

    law: Any
    sample: Any
    command: np.ndarray
    unconstrained: np.ndarray
    motion: np.ndarray


class Term:
    """Base class of a term of the hybrid law (see the module docstring).

    Subclass it, list the contributions in :attr:`kinds` and write those methods;
    the others are never called. For example, a joint damping fed forward:

    .. code-block:: python

        class JointDamping(Term):
            kinds = ("feedforward_torque",)

            def __init__(self, damping):  # [N m s/rad]
                self.damping = damping

            def feedforward_torque(self, step):
                return -self.damping * step.sample.theta_dot

    Attributes:
        kinds: The contributions the term makes (a subset of :data:`TERM_KINDS`).
        needs_state: The term reads the sampled state (the loop then gives it).
        active: Whether the term adds anything (after :meth:`setup`); an inactive
            term is left out of the law's sums.
        hold: Set by the QP law while one of its bounds is active (a term that
            integrates may stop integrating: conditional integration).
    """

    kinds: tuple[str, ...] = ()
    needs_state: bool = False
    active: bool = True
    hold: bool = False

    def setup(self, law: LawSetup) -> None:
        """Form what the term needs of the law (called once, at the law's construction)."""

    def reset(self) -> None:
        """Forget internal state before a run."""

    def task_rate(self, step: TaskStep) -> np.ndarray | None:
        """Task velocity ``(12,)`` [m/s, rad/s] added to :math:`S K_{zp} e_z`, or ``None``."""
        raise NotImplementedError(f"{type(self).__name__}.task_rate")

    def joint_rate(self, step: TaskStep) -> np.ndarray | None:
        """Joint rate ``(n_theta,)`` [rad/s] added to the command, or ``None``."""
        raise NotImplementedError(f"{type(self).__name__}.joint_rate")

    def sample_torque(self, state: SystemState) -> np.ndarray | None:
        """Torque ``(n_theta,)`` [N m] at the sampled configuration ``state.q``, or ``None``."""
        raise NotImplementedError(f"{type(self).__name__}.sample_torque")

    def feedforward_torque(self, step: FeedforwardStep) -> np.ndarray | None:
        """Torque ``(n_theta,)`` [N m] held over the next period, or ``None``."""
        raise NotImplementedError(f"{type(self).__name__}.feedforward_torque")


def _add(total, value):
    """``total + value`` where either may be ``None`` (nothing added)."""
    if value is None:
        return total
    return value if total is None else total + value


def _is_trusted(term: Term, kind: str) -> bool:
    method = getattr(type(term), kind, None)
    return bool(getattr(method, "_flexarm_trusted_output", False))


class TermList:
    """A law's terms, set up and sorted by contribution (list order kept within each).

    Args:
        terms: The terms (each a :class:`Term`, of no other law).
        setup: The law's fixed data.

    Attributes:
        terms: The terms, as given.
        needs_state: Whether an active term reads the sampled state.
        uses_sample_torque: Whether an active term gives a sample torque.
        has_task_terms: Whether an active term gives a task or joint rate.
        has_feedforward: Whether an active term gives a feed-forward torque.

    Raises:
        InvalidInputError: not a sequence (field ``terms``), an entry that is not a
            :class:`Term` or already belongs to a law (``terms[i]``), an unknown
            kind (``terms[i].kinds``), or a term's own bad parameters.
    """

    def __init__(self, terms: Sequence[Term], setup: LawSetup):
        if isinstance(terms, Term) or not isinstance(terms, Sequence) or isinstance(terms, str):
            raise InvalidInputError("terms", terms, "a list of Term objects")
        self.terms = tuple(terms)
        self._n = int(setup.servo_gain.size)
        by_kind = {kind: [] for kind in TERM_KINDS}
        for i, term in enumerate(self.terms):
            _check_term(i, term)
            term.setup(setup)
            term._flexarm_law = True  # set up for this law: no other may take it
            if term.active:
                for kind in term.kinds:
                    check = None if _is_trusted(term, kind) else f"terms[{i}].{kind}"
                    by_kind[kind].append((term, getattr(term, kind), check))
        self._task = tuple(by_kind["task_rate"])
        self._joint = tuple(by_kind["joint_rate"])
        self._sample = tuple(by_kind["sample_torque"])
        self._feedforward = tuple(by_kind["feedforward_torque"])
        active = [t for t in self.terms if t.active]
        self.needs_state = any(bool(t.needs_state) for t in active)
        self._stage_state = [t for t, _, _ in self._task + self._joint if t.needs_state]
        self.uses_sample_torque = bool(self._sample)
        self.has_task_terms = bool(self._task or self._joint)
        self.has_feedforward = bool(self._feedforward)

    def find(self, cls) -> Term | None:
        """The first active term of class ``cls``, or ``None``."""
        return next((t for t in self.terms if isinstance(t, cls) and t.active), None)

    def reset(self) -> None:
        """Every term's :meth:`Term.reset`."""
        for term in self.terms:
            term.reset()

    def set_hold(self, hold: bool) -> None:
        """:attr:`Term.hold` of every term (the QP law, after each sample)."""
        for term in self.terms:
            term.hold = hold

    def check_state(self, state) -> None:
        """Raise if a task- or joint-rate term needs the state and there is none."""
        if state is None and self._stage_state:
            name = type(self._stage_state[0]).__name__
            raise InvalidInputError("state", state, f"the sampled state (the {name} term needs it)")

    def task_rate(self, rate: np.ndarray, step: TaskStep) -> np.ndarray:
        """``rate`` (:math:`S K_{zp} e_z`) plus the task-rate terms, in order."""
        for _, method, check in self._task:
            rate = _add(rate, self._checked(method(step), check, 12))
        return rate

    def joint_rate(self, step: TaskStep) -> np.ndarray | None:
        """The sum of the joint-rate terms, or ``None``."""
        total = None
        for _, method, check in self._joint:
            total = _add(total, self._checked(method(step), check, self._n))
        return total

    def sample_torque(self, state: SystemState) -> np.ndarray | None:
        """The sum of the sample-torque terms at ``state`` [N m], or ``None``."""
        total = None
        for _, method, check in self._sample:
            total = _add(total, self._checked(method(state), check, self._n))
        return total

    def feedforward_torque(self, step: FeedforwardStep) -> np.ndarray | None:
        """The sum of the feed-forward terms [N m], or ``None``."""
        total = None
        for _, method, check in self._feedforward:
            total = _add(total, self._checked(method(step), check, self._n))
        return total

    @staticmethod
    def _checked(value, field: str | None, size: int):
        if field is None or value is None:
            return value
        return as_finite_vector(field, value, size)


def _check_term(i: int, term) -> None:
    if not isinstance(term, Term):
        raise InvalidInputError(
            f"terms[{i}]", term, "a Term (flexarm.control.laws.terms.Term, subclassed)"
        )
    if getattr(term, "_flexarm_law", False):
        raise InvalidInputError(f"terms[{i}]", term, "a term of no other law (one per law)")
    kinds = term.kinds
    if not isinstance(kinds, tuple | list) or not all(k in TERM_KINDS for k in kinds):
        raise InvalidInputError(f"terms[{i}].kinds", kinds, f"a tuple of names from {TERM_KINDS}")
