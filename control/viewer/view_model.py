"""What the 3-D view draws, computed before any server (``flexarm view``).

:func:`build_view_model` reads a run (:func:`~flexarm.control.viewer.playback.load_playback`),
builds its Pinocchio model and geometry, loads every mesh
(:func:`~flexarm.control.viewer.scene.load_meshes`), makes a
:class:`~flexarm.control.viewer.scene.BentLink` of each flexible link, and
measures the scene: its bounding box at ``t = 0``, the arms' bases, and the
largest displacement of any frame due to the deflections over the run,
:math:`d_{\\max} = \\max_{k, f} \\lVert p_f(q_k) - p_f(q_k|_{e = e_0}) \rVert`,
from which :func:`~flexarm.control.viewer.scene.magnification_range` gives the
default and the largest magnification.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.control.viewer.playback import Playback, load_playback
from flexarm.control.viewer.scene import BentLink, load_meshes, magnification_range
from flexarm.exceptions import InvalidInputError, URDFError
from flexarm.frames import frame_id
from flexarm.joints import set_joint_values

__all__ = ["ViewModel", "build_view_model", "exaggerate"]


def exaggerate(q, e_idx_q, e_rest, factor: float) -> np.ndarray:
    """``q`` with its deflections scaled by ``factor`` about their rest values [m or rad]."""
    q = np.array(q, dtype=float)
    q[e_idx_q] = e_rest + factor * (q[e_idx_q] - e_rest)
    return q


@dataclass(frozen=True, eq=False)
class ViewModel:
    """What is drawn, before any server: model, meshes, bent links, framing, magnification.

    Attributes:
        playback: The run.
        model: Its (reduced) Pinocchio model.
        meshes: Every geometry as a :class:`~flexarm.control.viewer.scene.Mesh`.
        bent: Bent link of each flexible link, by the frame id of its root.
        bounds: Lower and upper corner of the scene at ``t = 0`` [m].
        bases: Each arm's base position, world ``(2, 3)`` [m].
        d_max: Largest displacement of any frame due to the deflections [m].
        factor_default: Default magnification [-].
        factor_max: Largest magnification [-].
    """

    playback: Playback
    model: pin.Model
    meshes: list
    bent: dict
    bounds: tuple[np.ndarray, np.ndarray]
    bases: np.ndarray
    d_max: float
    factor_default: float
    factor_max: float
    hand1: int = field(default=0)

    @property
    def size(self) -> float:
        """Diagonal of the scene's bounding box [m]."""
        return float(np.linalg.norm(self.bounds[1] - self.bounds[0]))

    def object_pose(self, k: int, data: pin.Data) -> pin.SE3:
        """The object's simulated pose at sample ``k`` (``data`` at the true ``q``)."""
        pb = self.playback
        if pb.object_pose is not None:
            return pin.SE3(pin.exp3(pb.object_pose[1][k]), pb.object_pose[0][k])
        return data.oMf[self.hand1] * pin.SE3(pb.hand1_M_object)


def _models(pb: Playback, geometry: str):
    kinds = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
    try:
        model = pin.buildModelFromXML(pb.urdf)
        with warnings.catch_warnings():  # pinocchio warns that package_dirs are given twice
            warnings.simplefilter("ignore", UserWarning)
            geom = pin.buildGeomFromUrdfString(
                model, pb.urdf, kinds[geometry], package_dirs=list(pb.package_dirs)
            )
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"{pb.path.parent / 'pair.urdf'}: {exc}") from exc
    if pb.locked:
        q_ref = set_joint_values(model, pin.neutral(model), pb.locked, "playback.locked")
        ids = sorted(model.getJointId(n) for n in pb.locked)
        model, (geom,) = pin.buildReducedModel(model, [geom], ids, q_ref)
    if pb.q.shape[1] != model.nq:
        raise InvalidInputError(
            "playback.npz", str(pb.path), f"'q' with {model.nq} columns (pair.urdf)", f"it has {pb.q.shape[1]}"
        )  # fmt: skip
    return model, geom


def _scene_bounds(model, meshes, pb, hand1, q0):
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    pts = [
        m.vertices @ data.oMf[m.frame].rotation.T + data.oMf[m.frame].translation for m in meshes
    ]
    M = data.oMf[hand1] * pin.SE3(pb.hand1_M_object)
    half = 0.5 * pb.object_size
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    pts.append(corners @ M.rotation.T + M.translation)
    allp = np.vstack(pts)
    return allp.min(axis=0), allp.max(axis=0)


def _bases(model, data):
    out = []
    for prefix in ("arm1_", "arm2_"):
        ids = [j for j in range(1, model.njoints) if model.names[j].startswith(prefix)]
        out.append(data.oMi[min(ids)].translation.copy() if ids else np.zeros(3))
    return np.array(out)


def _largest_displacement(model, pb: Playback, samples: int = 100) -> float:
    """Largest displacement of any frame between ``q`` and ``q`` with rest deflections [m]."""
    if len(pb.e_idx_q) == 0:
        return 0.0
    data, rigid = model.createData(), model.createData()
    worst = 0.0
    for k in np.unique(np.linspace(0, len(pb.t) - 1, samples).astype(int)):
        pin.framesForwardKinematics(model, data, pb.q[k])
        pin.framesForwardKinematics(model, rigid, exaggerate(pb.q[k], pb.e_idx_q, pb.e_rest, 0.0))
        for a, b in zip(data.oMf, rigid.oMf, strict=True):
            worst = max(worst, float(np.linalg.norm(a.translation - b.translation)))
    return worst


def build_view_model(run_dir: str | Path, geometry: str = "visual") -> ViewModel:
    """Read a run and compute everything the view draws (no server).

    Raises:
        InvalidInputError: bad folder or playback file (see :func:`load_playback`).
        URDFError: a ``pair.urdf`` or mesh that cannot be read.
    """
    from flexarm.model import FlexibleModel

    if geometry not in ("visual", "collision"):
        raise InvalidInputError("geometry", geometry, "'visual' or 'collision'")
    pb = load_playback(run_dir)
    model, geom = _models(pb, geometry)
    links = FlexibleModel.from_urdf(pb.urdf, locked=pb.locked, kinematics_only=True).links
    hand1 = frame_id(model, pb.hand1_frame, "playback.hand1_frame")
    meshes = load_meshes(model, geom, pb.q[0])
    rest = model.createData()
    pin.framesForwardKinematics(model, rest, exaggerate(pb.q[0], pb.e_idx_q, pb.e_rest, 0.0))
    bent = {}
    for spec in links:
        b = BentLink.build(model, rest, spec)
        bent[b.root] = b
    bounds = _scene_bounds(model, meshes, pb, hand1, pb.q[0])
    d_max = _largest_displacement(model, pb)
    size = float(np.linalg.norm(bounds[1] - bounds[0]))
    default, top = magnification_range(d_max, size)
    return ViewModel(
        pb, model, meshes, bent, bounds, _bases(model, rest), d_max, default, top, hand1
    )
