"""The character of a mode: where its strain energy lies, and modes paired by character.

:func:`mode_character` splits each mode's strain energy
:math:`\\tfrac12\\phi^H K \\phi` over the flexible links and, per link, over
in-plane bending, out-of-plane bending and twist (:class:`ModeCharacter`);
:func:`match_modes` pairs the modes of two models by that character rather than
by order. :mod:`flexarm.modes` (the modal tables) re-exports these names.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import InvalidInputError

__all__ = [
    "CHARACTER_KINDS",
    "FREQUENCY_WEIGHT",
    "LINK_WEIGHT",
    "ModeCharacter",
    "match_modes",
    "mode_character",
]


#: The three kinds of strain energy of a flexible link, in :class:`ModeCharacter` order.
CHARACTER_KINDS = ("in-plane", "out-of-plane", "twist")


class ModeCharacter(NamedTuple):
    """Strain-energy fractions of each mode, per flexible link and kind.

    ``shares[i, k, c]`` is the fraction of mode ``i``'s strain energy
    :math:`\\tfrac12\\phi^H K\\phi` in link ``links[k]``'s kind
    ``CHARACTER_KINDS[c]`` (in-plane bending, out-of-plane bending, twist); each
    mode's shares sum to 1 (a mode without strain energy has all zeros).

    Attributes:
        links: Flexible link names, in :attr:`flexarm.model.FlexibleModel.links` order.
        shares: ``(n_modes, n_links, 3)`` [-].
    """

    links: tuple[str, ...]
    shares: np.ndarray

    def share(self, mode: int, link: str, kind: str) -> float:
        """Fraction of mode ``mode``'s strain energy in ``link``'s ``kind`` [-]."""
        if link not in self.links:
            raise InvalidInputError("link", link, f"one of {', '.join(self.links)}")
        if kind not in CHARACTER_KINDS:
            raise InvalidInputError("kind", kind, f"one of {', '.join(CHARACTER_KINDS)}")
        return float(self.shares[mode, self.links.index(link), CHARACTER_KINDS.index(kind)])

    def to_dict(self, mode: int) -> dict:
        """``{link: {kind: share}}`` of mode ``mode`` (JSON-ready)."""
        return {
            link: {kind: float(self.shares[mode, k, c]) for c, kind in enumerate(CHARACTER_KINDS)}
            for k, link in enumerate(self.links)
        }

    def label(self, mode: int, least: float = 0.1) -> str:
        """``"link3 twist 63 %, link5 out-of-plane 34 %"``: the shares of at least ``least``."""
        flat = [
            (float(self.shares[mode, k, c]), f"{link} {kind}")
            for k, link in enumerate(self.links)
            for c, kind in enumerate(CHARACTER_KINDS)
        ]
        big = sorted((x for x in flat if x[0] >= least), reverse=True)
        return ", ".join(f"{name} {100 * x:.0f} %" for x, name in big) or "no strain energy"


def _plane_normal(fmodel, data, link: str) -> np.ndarray | None:
    """Axis of the nearest inboard actuated revolute joint, in ``link``'s frame (``None``: none)."""
    model = fmodel.model
    fid = fmodel.frame_id(link)
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    theta = set(int(i) for i in fmodel.theta_idx_v)
    j = model.frames[fid].parentJoint
    while j > 0:
        jm = model.joints[j]
        for i in range(jm.idx_v, jm.idx_v + jm.nv):
            w = J[3:, i]
            if i in theta and np.linalg.norm(w) > 1e-12:
                return w / np.linalg.norm(w)
        j = model.parents[j]
    return None


def _spring_kinds(fmodel, q) -> np.ndarray:
    """``(n_e, n_links, 3)`` weights: how each spring's energy splits over links and kinds."""
    model = fmodel.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    names = [s.link for s in fmodel.links]
    out = np.zeros((fmodel.n_e, len(names), 3))
    axes = {"x": np.eye(3)[0], "y": np.eye(3)[1], "z": np.eye(3)[2]}
    normals, dirs = {}, {}
    for spec in fmodel.links:
        normals[spec.link] = _plane_normal(fmodel, data, spec.link)
        root = data.oMf[fmodel.frame_id(spec.link)]
        tip = root.actInv(data.oMf[fmodel.frame_id(f"{spec.link}_tip")]).translation
        dirs[spec.link] = tip / np.linalg.norm(tip)
    for i, spring in enumerate(fmodel.springs):
        k = names.index(spring.link)
        if spring.axis == "twist":
            out[i, k, 2] = 1.0
            continue
        spec = fmodel.links[k]
        label = spring.axis.split("_")[-1]
        b = axes[label] - (axes[label] @ dirs[spring.link]) * dirs[spring.link]
        b /= np.linalg.norm(b)
        n = normals[spring.link]
        # Without an inboard revolute joint the first bending axis counts as in-plane.
        w_out = float((b @ n) ** 2) if n is not None else float(label == spec.axes[1])
        out[i, k, 0], out[i, k, 1] = 1.0 - w_out, w_out
    return out


def mode_character(fmodel, shapes, q=None) -> ModeCharacter:
    """Strain-energy fractions of mode shapes per link: in-plane, out-of-plane bending, twist.

    A spring's share of mode :math:`\\phi`'s strain energy is
    :math:`\\tfrac12\\,\\mathrm{Re}(\\bar\\phi_i (K_{ee}\\phi)_i)` (the coupled
    deflection–slope entries of ``beam2`` stay within one bending plane, so the
    shares of a plane add up to its energy). A bending spring of deflection
    direction :math:`b` (link frame) counts as out-of-plane by
    :math:`(b\\cdot n)^2` and in-plane by the rest, :math:`n` the axis of the
    nearest inboard actuated revolute joint at ``q`` (the plane the arm moves
    in); ``twist`` springs are twist.

    Args:
        fmodel: The model the shapes belong to (an arm or a pair's ``fmodel``).
        shapes: Mode shapes, one column per mode, over all of ``v`` ``(nv, m)``
            or over the deflections ``(n_e, m)`` (e.g. :func:`locked_joint_modes`).
        q: Configuration that sets the joint axes [rad, m] (default: neutral).

    Raises:
        InvalidInputError: ``shapes`` of the wrong shape, a model without springs.
    """
    if fmodel.n_e == 0:
        raise InvalidInputError("fmodel", "rigid model", "a model with at least one spring")
    phi = np.asarray(shapes)
    if phi.ndim == 1:
        phi = phi[:, None]
    if phi.ndim != 2 or phi.shape[0] not in (fmodel.nv, fmodel.n_e):
        raise InvalidInputError(
            "shapes", getattr(phi, "shape", None), f"({fmodel.nv}, m) or ({fmodel.n_e}, m)"
        )
    if phi.shape[0] == fmodel.nv and fmodel.nv != fmodel.n_e:
        phi = phi[fmodel.e_idx_v]
    q = fmodel.neutral() if q is None else fmodel.check_q(q)
    energy = 0.5 * np.real(np.conj(phi) * (fmodel.K_ee @ phi))  # (n_e, m)
    shares = np.einsum("im,ikc->mkc", energy, _spring_kinds(fmodel, q))
    total = shares.sum(axis=(1, 2))
    scale = np.where(total > 0, total, 1.0)
    return ModeCharacter(tuple(s.link for s in fmodel.links), shares / scale[:, None, None])


#: Weight of :math:`|\\ln(f/f_{ref})|` against the overlap in :func:`match_modes` [-].
FREQUENCY_WEIGHT = 0.02
#: Weight of the overlap over links and kinds in :func:`match_modes` [-].
LINK_WEIGHT = 0.005


def _frequencies(name: str, value, n: int) -> np.ndarray:
    f = np.asarray(value, dtype=float)
    if f.shape != (n,) or not np.all(np.isfinite(f)) or np.any(f <= 0.0):
        raise InvalidInputError(name, value, f"{n} finite frequencies > 0 [Hz], one per mode")
    return f


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:math:`\\sum\\min(p, q)` of every row of ``a`` with every row of ``b``."""
    return np.minimum(a[:, None, :], b[None, :, :]).sum(axis=2)


def match_modes(
    reference: ModeCharacter,
    other: ModeCharacter,
    reference_frequencies=None,
    other_frequencies=None,
):
    """Pair each reference mode with a different mode of ``other`` of the closest character.

    The overlap of two splits is :math:`\\sum \\min(p, q)` (1: the same split,
    0: nothing in common). The pairing (:func:`scipy.optimize.linear_sum_assignment`)
    maximises, in this order of weight: the overlap of the kinds (in-plane,
    out-of-plane, twist, summed over the links); less :data:`FREQUENCY_WEIGHT`
    :math:`|\\ln(f/f_{ref})|` when both frequency lists are given, so that modes of
    the same kind (an arm's in-plane modes, in and out of phase) go to the nearer
    frequency; plus :data:`LINK_WEIGHT` times the overlap of the full split over
    links and kinds. The kinds come first because a coarse model can put a
    mode's energy in the wrong link (``paper`` at the straight posture) while
    still bending it the right way. Links are matched by name; a link ``other``
    lacks counts as zero.

    Args:
        reference: Characters of the reference modes.
        other: Characters of the modes to pair with them (at least as many).
        reference_frequencies: Their frequencies [Hz] (optional, with the next).
        other_frequencies: Frequencies of ``other``'s modes [Hz].

    Returns:
        ``(index, overlap)``: for each reference mode the index of its partner in
        ``other`` and the overlap of their full splits [-].

    Raises:
        InvalidInputError: ``other`` has fewer modes than ``reference``, or bad frequencies.
    """
    from scipy.optimize import linear_sum_assignment

    n_ref, n_other = len(reference.shares), len(other.shares)
    if n_other < n_ref:
        raise InvalidInputError("other", n_other, f"at least {n_ref} modes to pair with")
    pos = {name: k for k, name in enumerate(other.links)}
    aligned = np.zeros((n_other, len(reference.links), 3))
    for k, name in enumerate(reference.links):
        if name in pos:
            aligned[:, k] = other.shares[:, pos[name]]
    full = _overlap(reference.shares.reshape(n_ref, -1), aligned.reshape(n_other, -1))
    cost = -_overlap(reference.shares.sum(axis=1), other.shares.sum(axis=1)) - LINK_WEIGHT * full
    if reference_frequencies is not None and other_frequencies is not None:
        f_r = _frequencies("reference_frequencies", reference_frequencies, n_ref)
        f_o = _frequencies("other_frequencies", other_frequencies, n_other)
        cost = cost + FREQUENCY_WEIGHT * np.abs(np.log(f_o[None, :] / f_r[:, None]))
    rows, cols = linear_sum_assignment(cost)
    index = np.empty(n_ref, dtype=int)
    index[rows] = cols
    return index, full[np.arange(n_ref), index]
