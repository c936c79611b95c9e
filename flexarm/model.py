"""The flexible-arm model: a ``pin.Model`` plus the lumped springs.

:class:`FlexibleModel` is flexarm's own wrapper around a Pinocchio model read
from a flexible URDF (see :mod:`flexarm.urdf_swap`). Pinocchio knows nothing of
joint stiffness; the wrapper holds it, with the partition of the paper's
generalised coordinates :math:`q = [\\theta; e]` (eq. 8) into joint angles
:math:`\\theta` and elastic deflections :math:`e`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from .exceptions import InvalidInputError, URDFError
from .flexarm_element import CouplingRecord, SpringRecord, read_flexarm_element
from .frames import frame_id
from .input_checks import as_finite_vector
from .joint_dynamics import (
    DEFAULT_FRICTION_BAND,
    JointDynamics,
    check_dynamics_elements,
    read_joint_dynamics,
)
from .joints import lock_joints
from .sizes import MAX_URDF_JOINTS, check_fits, data_bytes
from .spec import FlexibleLinkSpec
from .springs import Spring, spring_layout
from .tip_gauge import TipGauge
from .urdf_check import check_urdf_tree
from .urdf_read import read_urdf_text, urdf_label

__all__ = ["FlexibleModel", "Spring"]


@dataclass(frozen=True, eq=False)
class FlexibleModel:
    """A Pinocchio model with lumped springs (paper eq. 8).

    .. math::

        L\\tau = M(q)\\ddot q + h(q,\\dot q) + K q + g(q) + J^T f

    Attributes:
        model: The Pinocchio model (never modified by flexarm after loading,
            apart from ``armature`` set at construction).
        springs: The springs, in Pinocchio joint order.
        links: The flexible-link specifications read from the URDF.
        theta_idx_v: Indices in ``v`` of the actuated joints :math:`\\theta`.
        e_idx_v: Indices in ``v`` of the deflections :math:`e`.
        e_idx_q: Indices in ``q`` of the deflections.
        K: Stiffness matrix, ``(nv, nv)``, non-zero on the deflection block
            [N/m, N m/rad]; diagonal except for coupled link models (``beam2``).
        C: Structural damping matrix, ``(nv, nv)`` [N s/m, N m s/rad].
        L: Actuation matrix ``(nv, n_theta)``: :math:`\\dot\\theta = L^T \\dot q`.
        urdf: The URDF text the model was built from.
        joint_dynamics: Damping and Coulomb friction of the actuated joints from
            the URDF's ``<dynamics>`` (:mod:`flexarm.joint_dynamics`); ``None``
            when the URDF gives none or it was turned off.
    """

    model: pin.Model
    springs: tuple[Spring, ...]
    links: tuple[FlexibleLinkSpec, ...]
    theta_idx_v: np.ndarray
    e_idx_v: np.ndarray
    e_idx_q: np.ndarray
    K: np.ndarray
    C: np.ndarray
    L: np.ndarray
    e_rest: np.ndarray
    urdf: str = field(repr=False)
    joint_dynamics: JointDynamics | None = None

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        armature: Mapping[str, float] | None = None,
        gravity: Sequence[float] | None = None,
        joint_dynamics: bool = True,
        friction_band: float = DEFAULT_FRICTION_BAND,
        locked: Mapping[str, float] | None = None,
    ) -> FlexibleModel:
        """Load a flexible URDF (path or XML text).

        A URDF without a ``<flexarm>`` element loads as a rigid arm (no springs).

        Args:
            urdf: Path or XML text of the flexible URDF.
            armature: Reflected rotor inertia per joint name, :math:`G_r^2 J_m`
                [kg m^2] (revolute) or [kg] (prismatic). Written to
                ``model.armature``.
            gravity: Gravity vector in the world frame [m/s^2]; default
                ``(0, 0, -9.81)``.
            joint_dynamics: Apply the actuated joints' ``<dynamics damping
                friction>`` (checked either way).
            friction_band: Coulomb regularisation band :math:`v_b` [rad/s or m/s].
            locked: Joints kept rigid, name to value [rad or m]; they are
                removed with :func:`flexarm.joints.lock_joints`.

        Raises:
            URDFError: malformed URDF, a spring joint that is missing or not
                a one-degree-of-freedom prismatic joint, or a negative joint
                damping or friction.
        """
        text = read_urdf_text(urdf)
        specs, records, couplings = read_flexarm_element(text)
        model = _pinocchio_model(text, urdf_label(urdf))
        if locked:
            model = lock_joints(model, locked)
        if gravity is not None:
            model.gravity.linear = as_finite_vector("gravity", gravity, 3)
        if armature:
            _set_armature(model, armature)
        fm = cls._build(model, specs, records, text, couplings)
        jd = read_joint_dynamics(model, fm.theta_idx_v, friction_band)
        if joint_dynamics and jd.active:
            fm = dataclasses.replace(fm, joint_dynamics=jd)
        return fm

    @classmethod
    def _build(
        cls,
        model,
        specs,
        records: Sequence[SpringRecord],
        text: str,
        couplings: Sequence[CouplingRecord] = (),
    ) -> FlexibleModel:
        """The model of ``model`` with its springs (:func:`flexarm.springs.spring_layout`)."""
        lay = spring_layout(model, records, couplings)
        return cls(
            model=model,
            springs=lay.springs,
            links=tuple(specs),
            theta_idx_v=lay.theta_idx_v,
            e_idx_v=lay.e_idx_v,
            e_idx_q=lay.e_idx_q,
            K=lay.K,
            C=lay.C,
            L=lay.L,
            e_rest=lay.e_rest,
            urdf=text,
        )

    # ------------------------------------------------------------------ helpers
    @property
    def nq(self) -> int:
        """Dimension of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Dimension of the velocity vector."""
        return self.model.nv

    @property
    def n_theta(self) -> int:
        """Number of actuated joint velocities."""
        return int(self.theta_idx_v.size)

    @property
    def n_e(self) -> int:
        """Number of elastic deflections."""
        return int(self.e_idx_v.size)

    @property
    def total_mass(self) -> float:
        """Total mass of all moving bodies [kg]."""
        return float(sum(self.model.inertias[i].mass for i in range(1, self.model.njoints)))

    def neutral(self) -> np.ndarray:
        """Neutral configuration with every spring at rest."""
        q = pin.neutral(self.model)
        q[self.e_idx_q] = self.e_rest
        return q

    def deflections(self, q) -> np.ndarray:
        """The deflection vector :math:`e` of a configuration [m]."""
        q = self.check_q(q)
        return q[self.e_idx_q] - self.e_rest

    def spring_force(self, q, v) -> np.ndarray:
        """Generalised spring and damping force :math:`-K(e-e_0) - C\\dot e` [N]."""
        q = self.check_q(q)
        v = self.check_v(v)
        tau = np.zeros(self.nv)
        tau[self.e_idx_v] = self.elastic_force(q[self.e_idx_q] - self.e_rest, v[self.e_idx_v])
        return tau

    def elastic_force(self, e, e_dot=None) -> np.ndarray:
        """:math:`-K_{ee} e - C_{ee}\\dot e` on the deflections (unchecked, hot path).

        Args:
            e: Deflections from rest, ``e_idx_v`` order [m, rad].
            e_dot: Their rates [m/s, rad/s]; ``None`` leaves damping out.
        """
        if self.coupled:
            f = -(self._K_ee @ e)
            if e_dot is not None:
                f -= self._C_ee @ e_dot
            return f
        f = -self._k_e * e
        if e_dot is not None:
            f -= self._c_e * e_dot
        return f

    @property
    def k_e(self) -> np.ndarray:
        """Diagonal spring stiffnesses in ``e_idx_v`` order [N/m, N m/rad] (see :attr:`K_ee`)."""
        return self._k_e

    @property
    def c_e(self) -> np.ndarray:
        """Damping coefficients in ``e_idx_v`` order [N s/m]."""
        return self._c_e

    @property
    def K_ee(self) -> np.ndarray:
        """Stiffness on the deflections, ``(n_e, n_e)`` [N/m, N m/rad]."""
        return self._K_ee

    @property
    def C_ee(self) -> np.ndarray:
        """Structural damping on the deflections, ``(n_e, n_e)``."""
        return self._C_ee

    @property
    def coupled(self) -> bool:
        """Whether the stiffness or damping matrix has off-diagonal entries."""
        return self._coupled

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("_tips", None)
        set_("_k_e", np.array([s.stiffness for s in self.springs]))
        set_("_c_e", np.array([s.damping for s in self.springs]))
        e = self.e_idx_v
        K_ee, C_ee = self.K[np.ix_(e, e)], self.C[np.ix_(e, e)]
        set_("_K_ee", K_ee)
        set_("_C_ee", C_ee)
        off = ~np.eye(e.size, dtype=bool)
        set_("_coupled", bool(np.any(K_ee[off] != 0.0) or np.any(C_ee[off] != 0.0)))

    def tip_deflections(self, q, check: bool = True) -> np.ndarray:
        """Deflection of each flexible link's elastic tip, ``(2 * n_links,)`` [m].

        For every link of :attr:`links` (in order), the displacement of its tip
        frame ``<link>_tip`` from its undeformed place, in the frame of the
        link's rigid root, along the link's two bending axes
        (:class:`flexarm.tip_gauge.TipGauge`). This is measured the same way for
        every link model; for the ``paper`` model it is exactly the two
        prismatic deflections.

        Args:
            q: Configuration ``(nq,)`` [rad, m].
            check: Validate ``q`` (an inner loop whose ``q`` comes from the
                integrator passes ``False``).
        """
        if check:
            q = self.check_q(q)
        return self.tip_gauge.deflections(q)

    def tip_deflection_rows(self, qs) -> np.ndarray:
        """:meth:`tip_deflections` of each configuration of a run, ``(n, nq) -> (n, 2 n_links)`` [m].

        Paper links (spring coordinates only) take one gather for all rows.

        Args:
            qs: Configurations, one per row [rad, m] (not validated: a recorded run).
        """
        return self.tip_gauge.rows(qs)

    @property
    def tip_gauge(self) -> TipGauge:
        """The :class:`~flexarm.tip_gauge.TipGauge` of the flexible links (made on first use)."""
        if self._tips is None:
            object.__setattr__(self, "_tips", TipGauge(self))
        return self._tips

    def spring_energy(self, q) -> float:
        """Potential energy of the springs :math:`\\tfrac12 e^T K e` [J]."""
        e = self.check_q(q)[self.e_idx_q] - self.e_rest
        if self._coupled:
            return 0.5 * float(e @ (self._K_ee @ e))
        return 0.5 * float(e @ (self.k_e * e))

    def check_q(self, q, name: str = "q") -> np.ndarray:
        """Validate a configuration vector (shape ``(nq,)``, finite)."""
        return as_finite_vector(name, q, self.nq)

    def check_v(self, v, name: str = "v") -> np.ndarray:
        """Validate a velocity vector (shape ``(nv,)``, finite)."""
        return as_finite_vector(name, v, self.nv)

    def frame_id(self, name: str) -> int:
        """Index of a frame, with a flexarm error for unknown or ambiguous names.

        See :func:`flexarm.frames.frame_id` (a link/joint name clash resolves
        to the link's body frame).
        """
        return frame_id(self.model, name)


def _pinocchio_model(text: str, label: str) -> pin.Model:
    """Pinocchio's model of a URDF text, after flexarm's own checks of the tree and sizes.

    Raises:
        URDFError: a malformed tree (:func:`flexarm.urdf_check.check_urdf_tree`),
            negative joint dynamics, more joints than Pinocchio's parser can
            recurse through, or a URDF Pinocchio refuses.
        InvalidInputError: a model whose data would not fit in memory.
    """
    check_urdf_tree(etree.fromstring(text.encode()), label)
    check_dynamics_elements(text)
    n_joints = text.count("<joint")
    if n_joints > MAX_URDF_JOINTS:
        raise URDFError(
            f"the URDF has {n_joints} joints, more than {MAX_URDF_JOINTS} (Pinocchio's "
            "parser recurses once per joint and crashes on much deeper chains)"
        )
    try:
        model = pin.buildModelFromXML(text)
    except Exception as exc:
        raise URDFError(f"Pinocchio cannot build a model from the URDF: {exc}") from exc
    check_fits(
        "urdf",
        f"a URDF of nv = {model.nv}",
        data_bytes(model.nv, model.njoints),
        f"one Pinocchio data object of this model (64 nv^3 bytes, nv = {model.nv})",
    )
    return model


def _set_armature(model: pin.Model, armature: Mapping[str, float]) -> None:
    """Write the reflected rotor inertias :math:`G_r^2 J_m` [kg m^2 or kg] to ``model.armature``."""
    for name, value in armature.items():
        if not model.existJointName(name):
            raise InvalidInputError("armature", name, "a joint name of the model")
        jid = model.getJointId(name)
        val = float(value)
        if not np.isfinite(val) or val < 0:
            raise InvalidInputError(f"armature[{name!r}]", value, "a finite value >= 0")
        j = model.joints[jid]
        model.armature[j.idx_v : j.idx_v + j.nv] = val
