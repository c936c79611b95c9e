"""One arm built once and evaluated at a calibration's parameter values: its locked-joint modes.

A calibration evaluates the same arm at hundreds of parameter values. Every
free parameter acts linearly on something the built model already holds, so
:class:`ArmModel` builds the flexible arm once (:func:`flexarm.urdf_swap.make_flexible`)
and changes, per evaluation, only:

* the deflection stiffness: each entry of :math:`K_{ee}` belongs to one link's
  bending or twist (the springs and couplings of every link model), and
  scales with that link's ``EI`` or ``GJ``;
* the structural damping: flexarm derives each spring's damping from the link's
  damping ratio and first frequency (:math:`c = 2\\zeta k/\\omega`, or
  :math:`2\\zeta\\sqrt{km}` for ``paper`` links), so an entry scales with
  :math:`\\zeta\\sqrt{s}` (:math:`s` its stiffness factor); the entries at
  :math:`\\zeta = 1` come from a second build;
* the payload: a point mass added to the inertia of the body that carries its
  frame (:func:`flexarm.payload.payload_inertia`).

tests/test_identify.py checks these updates against a model rebuilt from the
changed spec. At a posture (joints locked, the rest at 0) the arm settles under
gravity (fixed point of :math:`K_{ee}(e - e_0) = -g_e(q)`, as
:func:`flexarm.mechanics.static_equilibrium`), then

.. math::

    K_{ee}\\,\\phi = \\omega^2 M_{ee}(q)\\,\\phi, \\qquad
    \\zeta = \\frac{\\phi^T C_{ee}\\,\\phi}{2\\omega}

with mass-normalised :math:`\\phi` (modal damping). Modes of equal frequency (the
in-plane and out-of-plane pair of a straight arm of round rods) are rotated
within their eigenspace so that each is as purely in-plane or out-of-plane as
the pair allows: pairing them by character needs no arbitrary choice.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..exceptions import ConvergenceError, InvalidInputError
from ..mode_character import CHARACTER_KINDS, ModeCharacter, mode_character, spring_kinds
from ..model import FlexibleModel
from ..payload import Payload, payload_inertia
from ..spec import FlexibleLinkSpec
from ..urdf_swap import make_flexible
from .parameters import FreeParameter

__all__ = ["DEGENERATE_TOL", "ArmModel", "PostureModes"]

#: Relative eigenvalue gap below which modes form one (nearly) degenerate cluster [-]:
#: 1e-3 in eigenvalue, 0.05 % in frequency, a tenth of what a tap test resolves.
DEGENERATE_TOL = 1e-3
_STATICS_TOL = 1e-13
_STATICS_ITER = 200


class PostureModes(NamedTuple):
    """The locked-joint modes of the arm at one posture.

    Attributes:
        frequencies: Natural frequencies, increasing ``(n,)`` [Hz].
        damping: Modal damping ratios ``(n,)`` [-].
        kinds: Each mode's dominant character (:data:`~flexarm.mode_character.CHARACTER_KINDS`).
        character: The strain-energy shares (:class:`~flexarm.mode_character.ModeCharacter`).
        order: Each mode's rank among the modes of its kind (1: the first) ``(n,)``.
    """

    frequencies: np.ndarray
    damping: np.ndarray
    kinds: tuple[str, ...]
    character: ModeCharacter
    order: np.ndarray


class ArmModel:
    """An arm and its free parameters (module docstring).

    Args:
        urdf: The rigid arm's URDF (path or text).
        specs: Its flexible links at their nominal values.
        free: The free parameters (:func:`~flexarm.identify.parameters.parse_free`;
            :meth:`set_free` sets them later).
        payload: The payload (its nominal mass), or ``None``.
        armature: Reflected rotor inertia per joint name [kg m^2] (as
            :meth:`FlexibleModel.from_urdf`; locked joints do not move, so it
            changes nothing here but is kept for the same model).
        gravity: World gravity [m/s^2] (default ``(0, 0, -9.81)``).
    """

    def __init__(
        self,
        urdf,
        specs: Sequence[FlexibleLinkSpec],
        free: Sequence[FreeParameter] = (),
        payload: Payload | None = None,
        armature: Mapping[str, float] | None = None,
        gravity=None,
    ):
        self.specs, self.payload = list(specs), payload
        kw = {"armature": armature, "gravity": gravity, "joint_dynamics": False}
        self.fmodel = FlexibleModel.from_urdf(make_flexible(urdf, self.specs), **kw)
        unit = [dataclasses.replace(s, damping_ratio=1.0) for s in self.specs]
        fm1 = FlexibleModel.from_urdf(make_flexible(urdf, unit), **kw)
        self._K0 = self.fmodel.K_ee.copy()
        self._C1 = fm1.C_ee.copy()
        self._labels = _spring_groups(self.fmodel)
        ratio = {s.link: s.damping_ratio for s in self.specs}
        self._zeta0 = np.array([ratio[link] for link, _ in self._labels])[:, None] * np.ones_like(
            self._K0
        )
        self.set_free(free)
        self._payload_joint, self._base_inertia = None, None
        if payload is not None:
            j, _ = payload_inertia(self.fmodel.model, payload)
            self._payload_joint = j
            self._base_inertia = self.fmodel.model.inertias[j].copy()
        self._data = self.fmodel.model.createData()
        self._kinds_cache: dict = {}

    def set_free(self, free: Sequence[FreeParameter]) -> None:
        """Make ``free`` the parameters that :meth:`matrices` and :meth:`modes` take."""
        self.free = tuple(free)
        self._masks = [self._mask(p) for p in self.free]

    @property
    def nominal(self) -> np.ndarray:
        """The free parameters' nominal values [their units]."""
        return np.array([p.nominal for p in self.free])

    def matrices(self, values) -> tuple[np.ndarray, np.ndarray]:
        """:math:`K_{ee}` and :math:`C_{ee}` at ``values`` [N/m, N m/rad; N s/m, N m s/rad]."""
        stiff = np.ones_like(self._K0)
        zeta = self._zeta0
        for p, v, mask in zip(self.free, np.asarray(values, dtype=float), self._masks, strict=True):
            if p.field in ("EI", "GJ"):
                stiff = np.where(mask, v / p.nominal, stiff)
            elif p.field == "damping_ratio":
                zeta = np.where(mask, v, zeta)
        return self._K0 * stiff, self._C1 * zeta * np.sqrt(stiff)

    def set_payload(self, mass: float) -> None:
        """Give the payload ``mass`` [kg] in the model's inertias."""
        if self.payload is None:
            return
        p = dataclasses.replace(self.payload, mass=float(mass))
        _, inertia = payload_inertia(self.fmodel.model, p)
        self.fmodel.model.inertias[self._payload_joint] = self._base_inertia + inertia

    def modes(self, values, joints: Mapping[str, float], n: int | None = None) -> PostureModes:
        """The first ``n`` locked-joint modes at posture ``joints`` (name to angle [rad]).

        Raises:
            InvalidInputError: a joint the arm lacks.
            ConvergenceError: the arm buckles under gravity at these values.
        """
        values = np.asarray(values, dtype=float)
        mass = [v for p, v in zip(self.free, values, strict=True) if p.owner == "payload"]
        self.set_payload(mass[0] if mass else (self.payload.mass if self.payload else 0.0))
        K, C = self.matrices(values)
        q = self._statics(self.posture(joints), K)
        fm, data = self.fmodel, self._data
        M = pin.crba(fm.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        e = fm.e_idx_v
        w2, phi = scipy.linalg.eigh(K, M[np.ix_(e, e)])
        kinds_w = self._kinds(joints, q)
        phi = _aligned_pairs(w2, phi, K, kinds_w[:, :, 1].sum(axis=1))
        n = fm.n_e if n is None else min(int(n), fm.n_e)
        omega = np.sqrt(np.maximum(w2[:n], 0.0))
        zeta = np.einsum("im,ij,jm->m", phi[:, :n], C, phi[:, :n]) / (2.0 * omega)
        char = mode_character(fm, phi[:, :n], q, stiffness=K, kinds=kinds_w)
        kinds = tuple(CHARACTER_KINDS[int(np.argmax(char.shares[i].sum(axis=0)))] for i in range(n))
        order = np.array([kinds[: i + 1].count(k) for i, k in enumerate(kinds)])
        return PostureModes(omega / (2 * np.pi), zeta, kinds, char, order)

    def posture(self, joints: Mapping[str, float]) -> np.ndarray:
        """The configuration with ``joints`` at their angles, other joints and springs at rest."""
        fm = self.fmodel
        q = fm.neutral()
        for name, value in joints.items():
            if not fm.model.existJointName(name):
                raise InvalidInputError("joints", name, "a joint of the arm's URDF")
            j = fm.model.joints[fm.model.getJointId(name)]
            if j.nq != 1:
                raise InvalidInputError(f"joints.{name}", value, "a one-coordinate joint")
            q[j.idx_q] = float(value)
        return q

    # ------------------------------------------------------------------ pieces
    def _kinds(self, joints: Mapping[str, float], q: np.ndarray) -> np.ndarray:
        """:func:`~flexarm.mode_character.spring_kinds` at a posture, made once per posture.

        The kinds follow the joint axes and the links' directions; the sag moves
        them by its angle (milliradians), far below what could change a mode's
        dominant character, so the first evaluation's serve every later one.
        """
        key = tuple(sorted((str(k), float(v)) for k, v in joints.items()))
        if key not in self._kinds_cache:
            self._kinds_cache[key] = spring_kinds(self.fmodel, q)
        return self._kinds_cache[key]

    def _mask(self, p: FreeParameter) -> np.ndarray:
        """The entries of :math:`K_{ee}`, :math:`C_{ee}` that parameter ``p`` acts on."""
        kinds = {"EI": ("bend",), "GJ": ("twist",), "damping_ratio": ("bend", "twist")}
        hit = np.array(
            [link == p.owner and kind in kinds.get(p.field, ()) for link, kind in self._labels]
        )
        return hit[:, None] & hit[None, :]

    def _statics(self, q: np.ndarray, K: np.ndarray) -> np.ndarray:
        fm, data = self.fmodel, self._data
        q = q.copy()
        for _ in range(_STATICS_ITER):
            g = pin.computeGeneralizedGravity(fm.model, data, q)[fm.e_idx_v]
            e_new = fm.e_rest - np.linalg.solve(K, g)
            step = np.max(np.abs(e_new - q[fm.e_idx_q]), initial=0.0)
            q[fm.e_idx_q] = e_new
            if not np.all(np.isfinite(e_new)):
                break
            if step < _STATICS_TOL:
                return q
        raise ConvergenceError(
            "the arm's gravity sag did not converge at these parameter values (too soft a link)"
        )


def _spring_groups(fmodel: FlexibleModel) -> list[tuple[str, str]]:
    """Which link's bending or twist each spring belongs to (couplings stay within a group)."""
    labels = [(s.link, "twist" if s.axis == "twist" else "bend") for s in fmodel.springs]
    K = fmodel.K_ee
    for i, j in zip(*np.nonzero(K), strict=True):
        if labels[i] != labels[j]:
            raise InvalidInputError(
                "specs", (labels[i], labels[j]), "couplings within one link's bending or twist"
            )
    return labels


def _aligned_pairs(w2, phi, K, w_out) -> np.ndarray:
    """``phi`` with each (near-)degenerate cluster rotated to pure in-plane / out-of-plane modes.

    Within a cluster of eigenvalues closer than :data:`DEGENERATE_TOL` the basis
    eigh returns is arbitrary (exactly degenerate) or mixes the two characters
    as a perturbation far smaller than any measurement tips it (nearly
    degenerate). The cluster's shapes are rotated to diagonalise their
    out-of-plane strain energy, and ordered by their Rayleigh quotients
    :math:`\\phi^T K \\phi` so that the lower eigenvalue keeps the shape nearer to it:
    a mode's character, and so its pair, changes continuously with the parameters.
    """
    phi = phi.copy()
    i, n = 0, w2.size
    W = 0.5 * (w_out[:, None] * K + K * w_out[None, :])
    while i < n:
        j = i + 1
        while j < n and abs(w2[j] - w2[i]) <= DEGENERATE_TOL * max(abs(w2[i]), 1e-30):
            j += 1
        if j - i > 1:
            block = phi[:, i:j]
            _, V = np.linalg.eigh(block.T @ W @ block)
            rotated = block @ V
            rayleigh = np.einsum("im,ij,jm->m", rotated, K, rotated)
            phi[:, i:j] = rotated[:, np.argsort(rayleigh, kind="stable")]
        i = j
    return phi
