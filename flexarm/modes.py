"""Natural frequencies, damping ratios and mode shapes of the closed chain.

Two of the three cases of the modal analysis live here (the third, the sampled
loop with the hybrid controller, is :func:`flexarm.control.scenario.linear_loop.modal_analysis`):

* **Joints locked** (:func:`locked_modes`): :math:`\\delta\\theta = 0`; the
  deflections move on the null space :math:`N_e` of the deflection columns
  :math:`A_e` of the grasp constraint,

  .. math::

      N_e^T K_{\\ell,ee} N_e\\,\\phi = \\omega^2\\,N_e^T M_{ee} N_e\\,\\phi, \\qquad
      f = \\frac{\\omega}{2\\pi}, \\qquad \\zeta = \\frac{\\phi^T N_e^T C_{ee} N_e \\phi}{2\\omega}

  (mass-normalised :math:`\\phi`; modal damping, the damping matrix is not assumed
  proportional elsewhere). :math:`K_\\ell` is the linearised stiffness of
  :mod:`flexarm.linearize` (springs plus geometric terms; the symmetric part is used).
* **Servo loop closed, controller off** (:func:`servo_modes`): the eigenvalues
  :math:`s` of the minimal continuous model (eq. 32 in independent coordinates)
  with a constant command.

Each mode's **character** (:func:`mode_character`) is the split of its strain
energy :math:`\\tfrac12\\phi^H K \\phi` over the flexible links and, per link,
over in-plane bending, out-of-plane bending and twist; :func:`match_modes` pairs
the modes of two models by character rather than by order.

Each eigenvalue :math:`s` is reported as its natural frequency
:math:`|s|/2\\pi` [Hz] and damping ratio :math:`\\zeta = -\\mathrm{Re}\\,s/|s|`; of
a complex pair only the member with :math:`\\mathrm{Im}\\,s > 0` is listed. Discrete
eigenvalues :math:`z` are mapped by :math:`s = \\ln z / T` (:func:`discrete_modes`).
A zero eigenvalue (a position the servo does not restore) has ``kind = "rigid"``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from .input_checks import check_positive
from .linearize import Linearization, _constraint_matrix, _rank
from .mode_character import CHARACTER_KINDS, ModeCharacter, match_modes, mode_character

__all__ = [
    "CHARACTER_KINDS",
    "DEADBEAT_TOL",
    "RIGID_TOL",
    "ModalTable",
    "ModeCharacter",
    "continuous_modes",
    "discrete_modes",
    "locked_modes",
    "match_modes",
    "mode_character",
    "servo_modes",
]

#: Eigenvalues with ``|s|`` below this are rigid (zero) modes [1/s].
RIGID_TOL = 1e-6
#: Discrete eigenvalues with ``|z|`` below this are deadbeat (left out of tables).
DEADBEAT_TOL = 1e-8


class ModalTable(NamedTuple):
    """Modes of one case, sorted by frequency.

    Attributes:
        case: ``"locked"``, ``"servo"`` or ``"loop"``.
        frequencies: Natural frequencies :math:`|s|/2\\pi` [Hz].
        damping_ratios: :math:`\\zeta` [-] (negative: unstable).
        eigenvalues: Continuous eigenvalues :math:`s` [1/s] (complex).
        kinds: ``"oscillatory"``, ``"real"`` or ``"rigid"`` per mode.
        shapes: Mode shapes in tangent coordinates :math:`\\delta q`, one column per
            mode, ``(nv, n_modes)`` (complex; largest entry 1).
        magnitudes: :math:`|z|` of discrete eigenvalues (``None`` for continuous cases).
    """

    case: str
    frequencies: np.ndarray
    damping_ratios: np.ndarray
    eigenvalues: np.ndarray
    kinds: tuple
    shapes: np.ndarray
    magnitudes: np.ndarray | None = None

    def oscillatory(self) -> ModalTable:
        """Only the oscillatory modes (complex pairs)."""
        keep = np.array([k == "oscillatory" for k in self.kinds], dtype=bool)
        return ModalTable(
            self.case,
            self.frequencies[keep],
            self.damping_ratios[keep],
            self.eigenvalues[keep],
            tuple(k for k, m in zip(self.kinds, keep, strict=True) if m),
            self.shapes[:, keep],
            None if self.magnitudes is None else self.magnitudes[keep],
        )

    def to_dict(self) -> dict:
        """JSON-ready rows (frequencies [Hz], damping ratios, eigenvalues)."""
        rows = []
        for i in range(len(self.frequencies)):
            row = {
                "frequency_hz": float(self.frequencies[i]),
                "damping_ratio": float(self.damping_ratios[i]),
                "eigenvalue_real": float(self.eigenvalues[i].real),
                "eigenvalue_imag": float(self.eigenvalues[i].imag),
                "kind": self.kinds[i],
            }
            if self.magnitudes is not None:
                row["abs_z"] = float(self.magnitudes[i])
            rows.append(row)
        return {"case": self.case, "modes": rows}


def _normalise(shapes: np.ndarray) -> np.ndarray:
    out = np.array(shapes, dtype=complex)
    for j in range(out.shape[1]):
        k = int(np.argmax(np.abs(out[:, j])))
        if abs(out[k, j]) > 0:
            out[:, j] /= out[k, j]
    return out


def continuous_modes(case: str, eigenvalues, shapes, magnitudes=None) -> ModalTable:
    """A :class:`ModalTable` from continuous eigenvalues and their shapes (columns)."""
    s = np.asarray(eigenvalues, dtype=complex)
    shapes = np.asarray(shapes, dtype=complex)
    mag = np.abs(s)
    keep = np.where(mag < RIGID_TOL, True, s.imag >= -1e-9 * np.maximum(mag, 1.0))
    # Of a complex pair keep Im > 0; real eigenvalues have Im = 0.
    s, shapes = s[keep], shapes[:, keep]
    mags = None if magnitudes is None else np.asarray(magnitudes)[keep]
    mag = np.abs(s)
    order = np.argsort(mag, kind="stable")
    s, shapes, mag = s[order], shapes[:, order], mag[order]
    mags = None if mags is None else mags[order]
    kinds = []
    zeta = np.empty(s.size)
    for i, si in enumerate(s):
        if mag[i] < RIGID_TOL:
            kinds.append("rigid")
            zeta[i] = 0.0
            mag[i] = 0.0
        else:
            kinds.append("oscillatory" if abs(si.imag) > 1e-9 * mag[i] else "real")
            zeta[i] = -si.real / mag[i]
    return ModalTable(case, mag / (2 * np.pi), zeta, s, tuple(kinds), _normalise(shapes), mags)


def discrete_modes(case: str, eigenvalues, shapes, sample_time: float) -> ModalTable:
    """Modes of a discrete system: :math:`s = \\ln z / T` (principal branch).

    Deadbeat eigenvalues (:math:`|z| <` :data:`DEADBEAT_TOL`, e.g. held-command
    directions no sensor sees) have no finite frequency and are left out.

    Args:
        case: Case name.
        eigenvalues: Discrete eigenvalues :math:`z`.
        shapes: Their shapes in :math:`\\delta q` (columns).
        sample_time: :math:`T` [s].
    """
    T = check_positive("sample_time", sample_time)
    z = np.asarray(eigenvalues, dtype=complex)
    keep = np.abs(z) >= DEADBEAT_TOL
    z = z[keep]
    return continuous_modes(case, np.log(z) / T, np.asarray(shapes)[:, keep], magnitudes=np.abs(z))


def locked_modes(lin: Linearization, system) -> ModalTable:
    """Closed-chain modes with every actuated joint locked (see the module docstring).

    Args:
        lin: A linearisation (:func:`flexarm.linearize.linearize`).
        system: The cooperative system it was built from.
    """
    fm = system.fmodel
    e = fm.e_idx_v
    A = _constraint_matrix(system, system.model.createData(), lin.point.q)[:, e]
    r, _, Vt = _rank(A)
    N_e = Vt[r:].T
    full = lin.full
    M = N_e.T @ full.M[np.ix_(e, e)] @ N_e
    K = N_e.T @ full.K[np.ix_(e, e)] @ N_e
    C = N_e.T @ fm.C[np.ix_(e, e)] @ N_e
    w2, phi = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    w = np.sqrt(np.maximum(w2, 0.0))
    zeta = np.array(
        [phi[:, i] @ C @ phi[:, i] / (2 * w[i]) if w[i] > 0 else 0.0 for i in range(w.size)]
    )
    s = -zeta * w + 1j * w * np.sqrt(np.maximum(1 - zeta**2, 0.0))
    shapes = np.zeros((system.nv, w.size))
    shapes[e] = N_e @ phi
    # |s| = omega for zeta <= 1: the frequencies are the undamped ones.
    return continuous_modes("locked", s, shapes)


def servo_modes(lin: Linearization) -> ModalTable:
    """Modes of the minimal model with the servo loop closed and a constant command."""
    m = lin.minimal
    s, V = np.linalg.eig(m.A)
    n = m.n
    return continuous_modes("servo", s, m.basis @ V[n:])
