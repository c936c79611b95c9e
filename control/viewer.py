"""3-D playback of a run (``flexarm view RUN_DIR``) with Pinocchio's ViserVisualizer.

:func:`view_run` reads what :func:`flexarm.control.pair.run_pair` wrote
(``pair.urdf`` with the arms' visuals and ``playback.npz`` with the sampled
configurations), shows both arms and the object in a browser through
``pinocchio.visualize.ViserVisualizer`` (the viser web server), and plays the
run back: a time slider, a play checkbox and the exaggeration factor of the
deflections,

.. math::

    q_{\\text{shown}} = q \\text{ with } e \\leftarrow e_0 + \\kappa\\,(e - e_0),

so that millimetre deflections become visible (:math:`\\kappa = 1` shows the
true pose). The object is drawn as a box carried by hand 1.
"""

from __future__ import annotations

import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.exceptions import InvalidInputError
from flexarm.frames import frame_id
from flexarm.joints import set_joint_values
from flexarm.validation import check_positive

__all__ = ["RunViewer", "exaggerate", "view_run"]


def exaggerate(q, e_idx_q, e_rest, factor: float) -> np.ndarray:
    """``q`` with its deflections scaled by ``factor`` about their rest values [m]."""
    q = np.array(q, dtype=float)
    q[e_idx_q] = e_rest + factor * (q[e_idx_q] - e_rest)
    return q


@dataclass(eq=False)
class RunViewer:
    """A running viewer: the viser server and its playback thread.

    Attributes:
        url: Address of the page (``http://host:port``).
        visualizer: The ``pinocchio.visualize.ViserVisualizer``.
    """

    url: str
    visualizer: object
    _stop: threading.Event
    _thread: threading.Thread

    def stop(self) -> None:
        """Stop playback and the web server."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.visualizer.viewer.stop()


def _load(run_dir: Path):
    npz, urdf = run_dir / "playback.npz", run_dir / "pair.urdf"
    for f in (npz, urdf):
        if not f.is_file():
            raise InvalidInputError(
                "run_dir", str(run_dir), "a folder written by `flexarm run`", f"no {f.name}"
            )
    return dict(np.load(npz)), urdf.read_text()


def view_run(
    run_dir: str | Path,
    factor: float = 20.0,
    host: str = "127.0.0.1",
    port: int = 8080,
    speed: float = 1.0,
    block: bool = True,
    geometry: str = "visual",
) -> RunViewer:
    """Show a run in the browser and play it back.

    Args:
        run_dir: Folder written by ``flexarm run``.
        factor: Exaggeration :math:`\\kappa` of the deflections [-].
        host: Address the server listens on.
        port: Its port.
        speed: Playback speed (1 = real time).
        block: Serve until interrupted (Ctrl-C); else return the running viewer.
        geometry: ``"visual"`` (the URDF's visual meshes) or ``"collision"``
            (its collision shapes: coarser, much quicker to load).
    """
    import viser
    from pinocchio.visualize import ViserVisualizer

    kinds = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
    if geometry not in kinds:
        raise InvalidInputError("geometry", geometry, "'visual' or 'collision'")
    factor = check_positive("factor", factor)
    speed = check_positive("speed", speed)
    run_dir = Path(run_dir)
    data, urdf = _load(run_dir)
    package_dirs = [str(p) for p in data["package_dirs"]]
    model = pin.buildModelFromXML(urdf)
    with warnings.catch_warnings():  # pinocchio warns that package_dirs are given twice
        warnings.simplefilter("ignore", UserWarning)
        visual = pin.buildGeomFromUrdfString(
            model, urdf, kinds[geometry], package_dirs=package_dirs
        )
    locked = dict(zip(data["locked_names"].tolist(), data["locked_values"].tolist(), strict=True))
    if locked:
        q_ref = set_joint_values(model, pin.neutral(model), locked, "locked")
        ids = sorted(model.getJointId(n) for n in locked)
        model, (visual,) = pin.buildReducedModel(model, [visual], ids, q_ref)
    qs = data["q"]
    if qs.ndim != 2 or qs.shape[1] != model.nq:
        raise InvalidInputError("playback.q", qs.shape, f"(N, {model.nq}) configurations")
    e_idx_q, e_rest, t = data["e_idx_q"], data["e_rest"], data["t"]
    viz = ViserVisualizer(model, pin.GeometryModel(), visual)  # one geometry set, loaded once
    # The server is made here: pinocchio 4.1 passes the port under viser 0.x's name.
    server = viser.ViserServer(host=host, port=int(port), verbose=False)
    viz.initViewer(viewer=server, loadModel=True)
    hand = frame_id(model, str(data["hand1_frame"]), "hand1_frame")
    hand_M_object = pin.SE3(data["transform_object_to_hand1"])
    vdata = model.createData()
    box = server.scene.add_box(
        "object", dimensions=tuple(data["object_size"]), color=(200, 120, 40)
    )
    gui_t = server.gui.add_slider("t [s]", min=0.0, max=float(t[-1]), step=float(t[1] - t[0]), initial_value=0.0)  # fmt: skip
    gui_play = server.gui.add_checkbox("play", initial_value=True)
    gui_k = server.gui.add_number("deflection x", initial_value=factor, min=1.0, max=1000.0)
    server.gui.add_markdown(f"**{data['name']}**")

    def show(k: int) -> None:
        q = exaggerate(qs[k], e_idx_q, e_rest, float(gui_k.value))
        viz.display(q)
        pin.framesForwardKinematics(model, vdata, q)
        M = vdata.oMf[hand] * hand_M_object
        box.position = tuple(M.translation)
        box.wxyz = tuple(np.roll(pin.Quaternion(M.rotation).coeffs(), 1))

    stop = threading.Event()

    def loop() -> None:
        start, t0 = time.monotonic(), 0.0
        while not stop.is_set():
            if gui_play.value:
                now = t0 + speed * (time.monotonic() - start)
                if now > t[-1]:
                    start, t0, now = time.monotonic(), 0.0, 0.0
                gui_t.value = float(now)
            else:
                start, t0 = time.monotonic(), float(gui_t.value)
            show(int(np.clip(np.searchsorted(t, gui_t.value), 0, len(t) - 1)))
            stop.wait(0.04)

    show(0)
    thread = threading.Thread(target=loop, daemon=True, name="flexarm-view")
    thread.start()
    viewer = RunViewer(f"http://{host}:{server.get_port()}", viz, stop, thread)
    if block:  # pragma: no cover - interactive
        print(f"flexarm view: {viewer.url} (Ctrl-C to stop)")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        viewer.stop()
    return viewer
