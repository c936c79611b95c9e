"""Tip deflections of the flexible links, measured the same way for every link model.

:class:`TipGauge` measures, for every flexible link of a
:class:`~flexarm.model.FlexibleModel`, the displacement of its tip frame
``<link>_tip`` from its undeformed place, in the frame of the link's rigid
root, along the link's two bending axes [m]. For ``paper`` links this is
exactly the two prismatic deflections (a gather from ``q``); for the other
models, forward kinematics of the tip relative to the root.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["TipGauge"]

_UNIT = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class TipGauge:
    """The tip deflections of a model's flexible links (module docstring).

    Args:
        fmodel: The :class:`~flexarm.model.FlexibleModel` (its frames, links and
            springs at construction; frames added later are found again).
    """

    def __init__(self, fmodel):
        self.model = fmodel.model
        self.n_links = len(fmodel.links)
        self._data = None
        model = fmodel.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, fmodel.neutral())
        tips = []
        for spec in fmodel.links:
            own = [s for s in fmodel.springs if s.link == spec.link]
            if spec.model == "paper":
                idx = np.array([s.idx_q for s in own])
                tips.append(("q", idx, np.array([s.rest for s in own])))
                continue
            root_id = fmodel.frame_id(spec.link)
            tip_id = fmodel.frame_id(f"{spec.link}_tip")
            p0 = data.oMf[root_id].actInv(data.oMf[tip_id]).translation.copy()
            axes = np.array([_UNIT[a] for a in spec.axes])
            tips.append(("fk", root_id, (tip_id, p0, axes)))
        self._tips = tips
        self._gather = None
        # All-paper links: the same subtraction as the loop's, for all links at once.
        if tips and all(kind == "q" for kind, _, _ in tips):
            idx = np.concatenate([a for _, a, _ in tips])
            rest = np.concatenate([b for _, _, b in tips])
            self._gather = (idx, rest)

    def deflections(self, q) -> np.ndarray:
        """The tip deflections at ``q`` (not validated), ``(2 * n_links,)`` [m]."""
        if self._gather is not None:  # spring coordinates only (paper links): one gather
            idx, rest = self._gather
            return q[idx] - rest
        out = np.empty(2 * self.n_links)
        data = None
        for i, (kind, a, b) in enumerate(self._tips):
            if kind == "q":
                out[2 * i : 2 * i + 2] = q[a] - b
                continue
            if data is None:
                data = self._data
                if data is None or len(data.oMf) != self.model.nframes:
                    # (Re)made here: frames may be added to the model after loading.
                    data = self._data = self.model.createData()
                pin.framesForwardKinematics(self.model, data, q)
            root_id, tip_id, p0, axes = a, b[0], b[1], b[2]
            rel = data.oMf[root_id].actInv(data.oMf[tip_id])
            out[2 * i : 2 * i + 2] = axes @ (rel.translation - p0)
        return out

    def rows(self, qs) -> np.ndarray:
        """:meth:`deflections` of each row of ``qs`` ``(n, nq) -> (n, 2 n_links)`` [m]."""
        qs = np.asarray(qs, dtype=float)
        if self._gather is not None:
            idx, rest = self._gather
            return qs[:, idx] - rest
        return np.array([self.deflections(q) for q in qs]).reshape(len(qs), 2 * self.n_links)
