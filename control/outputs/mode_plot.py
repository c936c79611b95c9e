"""Mode-shape figure: the pair drawn at rest and deformed in each of its first modes.

Each arm is drawn as the polyline through its joint origins to the hand, and the
object as the segment between the two object frames (the hands' virtual-stick
tips coincide with the object centre, so it is drawn hand to hand). A mode shape
:math:`\\phi` (tangent coordinates :math:`\\delta q`, real part) is drawn at
:math:`q_0 \\oplus \\alpha\\,\\mathrm{Re}\\,\\phi`, with :math:`\\alpha` chosen so that
the largest point displacement is ``amplitude`` metres (first-order estimate
from the joint Jacobians).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.cooperative import CooperativeSystem
from flexarm.exceptions import InvalidInputError
from flexarm.input_checks import check_positive
from flexarm.modes import ModalTable, mode_character

__all__ = ["chain_points", "mode_scale", "plot_mode_shapes"]


def chain_points(system: CooperativeSystem, q) -> list[np.ndarray]:
    """Joint origins from base to hand of each arm, world frame, ``[(n1, 3), (n2, 3)]`` [m]."""
    q = system.fmodel.check_q(q)
    model = system.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out = []
    for arm in system.arms:
        chain = []
        j = arm.hand_joint
        while j > 0:
            chain.append(data.oMi[j].translation.copy())
            j = model.parents[j]
        pts = [data.oMf[arm.hand_frame].translation.copy(), *chain]
        out.append(np.array(pts[::-1]))
    return out


def mode_scale(system: CooperativeSystem, q, shape, amplitude: float) -> float:
    """:math:`\\alpha` such that the largest joint-origin displacement of ``shape`` is ``amplitude`` [m]."""
    amplitude = check_positive("amplitude", amplitude)
    shape = np.real(np.asarray(shape, dtype=complex))
    model = system.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    largest = 0.0
    for j in range(1, model.njoints):
        J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
        largest = max(largest, float(np.linalg.norm(J[:3] @ shape)))
    return amplitude / largest if largest > 0 else 0.0


def plot_mode_shapes(
    system: CooperativeSystem,
    q0,
    table: ModalTable,
    n_modes: int = 4,
    amplitude: float = 0.05,
    path: str | Path | None = None,
):
    """One row per mode: top view (x-y) and side view (x-z), rest dashed, deformed solid.

    Each panel's title gives the mode's frequency, damping ratio and character
    (strain-energy shares of 20 % and more, :func:`flexarm.modes.mode_character`).

    Args:
        system: The cooperative system.
        q0: The posture the modes were computed at [rad, m].
        table: A :class:`~flexarm.modes.ModalTable` (rigid modes are skipped).
        n_modes: Number of modes to draw.
        amplitude: Largest drawn displacement [m].
        path: PNG file to write (optional).

    Returns:
        The matplotlib figure.
    """
    if not isinstance(table, ModalTable):
        raise InvalidInputError("table", table, "a ModalTable")
    if not isinstance(n_modes, int) or n_modes < 1:
        raise InvalidInputError("n_modes", n_modes, "an integer >= 1")
    keep = [i for i, k in enumerate(table.kinds) if k != "rigid"][:n_modes]
    fig = _mode_figure(len(keep), path)
    rest = chain_points(system, q0)
    character = mode_character(system.fmodel, table.shapes, q0)
    for row, i in enumerate(keep):
        shape = np.real(table.shapes[:, i])
        alpha = mode_scale(system, q0, shape, amplitude)
        moved = chain_points(system, pin.integrate(system.model, q0, alpha * shape))
        title = (
            f"{table.case} mode {i + 1}: {table.frequencies[i]:.4g} Hz, "
            f"zeta = {table.damping_ratios[i]:.3f}\n{character.label(i, 0.2)}"
        )
        for col, (a, b, name) in enumerate(_VIEWS):
            ax = fig.add_subplot(len(keep), 2, 2 * row + col + 1)
            _draw_view(ax, rest, moved, a, b, name)
            ax.set_title(title, fontsize=7)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


#: (horizontal axis, vertical axis, vertical axis' name) of the two views: top (x-y), side (x-z).
_VIEWS = ((0, 1, "y"), (0, 2, "z"))


def _mode_figure(n_rows: int, path):
    """An empty figure for ``n_rows`` modes (no pyplot when writing a file).

    Args:
        n_rows: Modes drawn, one row each.
        path: The PNG file to write, or None (then pyplot's figure).

    Returns:
        The figure.
    """
    if path is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 2.4 * n_rows))
        FigureCanvasAgg(fig)
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(8, 2.4 * n_rows))


def _draw_view(ax, rest: list, moved: list, a: int, b: int, name: str) -> None:
    """One view of the pair: the arms and the object at rest (dashed grey) and deformed (solid).

    Args:
        ax: The panel.
        rest: :func:`chain_points` at rest, world frame [m].
        moved: :func:`chain_points` deformed, world frame [m].
        a: World axis drawn horizontally (0: x).
        b: World axis drawn vertically (1: y, top view; 2: z, side view).
        name: Name of axis ``b`` (``"y"`` keeps the top view's aspect ratio 1).
    """
    for pts0, pts in zip(rest, moved, strict=True):
        ax.plot(pts0[:, a], pts0[:, b], "--", color="0.6", lw=1)
        ax.plot(pts[:, a], pts[:, b], "o-", ms=3, lw=1.5)
    ax.plot([rest[0][-1, a], rest[1][-1, a]], [rest[0][-1, b], rest[1][-1, b]], "--", c="0.6")
    ax.plot([moved[0][-1, a], moved[1][-1, a]], [moved[0][-1, b], moved[1][-1, b]], "k-")
    ax.set_xlabel("x [m]")
    ax.set_ylabel(f"{name} [m]")
    if name == "y":
        ax.set_aspect("equal", adjustable="datalim")
