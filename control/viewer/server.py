"""3-D playback of a run (``flexarm view RUN_DIR``) in the browser, with viser.

:func:`view_run` reads what :func:`flexarm.control.config.pair.run_pair` wrote
(:func:`~flexarm.control.viewer.playback.load_playback`), draws both arms, the
object and a ground grid on a `viser <https://viser.studio>`_ web server and
plays the run back: a time slider, a play checkbox and the magnification
:math:`\\kappa` of the deflections,

.. math::

    q_{\\text{shown}} = q \\text{ with } e \\leftarrow e_0 + \\kappa\\,(e - e_0).

The elastic part of each flexible link is drawn bent between its root and its
tip (:class:`~flexarm.control.viewer.scene.BentLink`), so a magnified
deflection bends the link; the object is drawn at its own simulated pose (at
the true, unmagnified configuration). The default :math:`\\kappa` shows the
run's largest deflection at a few per cent of the scene's size, and
:math:`\\kappa` is bounded (:func:`~flexarm.control.viewer.scene.magnification_range`).
The camera frames both arms and the object when the page opens.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexarm.control.viewer.scene import (
    MAX_FRACTION,
    frame_camera,
    ground_height,
    nice_number,
)
from flexarm.control.viewer.view_model import ViewModel, build_view_model, exaggerate
from flexarm.exceptions import FlexarmError, InvalidInputError
from flexarm.input_checks import check_positive

__all__ = ["PortInUseError", "RunViewer", "ViewModel", "build_view_model", "exaggerate", "view_run"]


class PortInUseError(FlexarmError):
    """The viewer's port is taken by another program."""


def _wxyz(R) -> tuple:
    """The unit quaternion ``(w, x, y, z)`` of the rotation matrix ``R``."""
    return tuple(np.roll(pin.Quaternion(np.asarray(R)).coeffs(), 1))


@dataclass(eq=False)
class RunViewer:
    """A running viewer: the viser server, its scene and its playback thread.

    Attributes:
        url: Address of the page (``http://host:port``).
        server: The ``viser.ViserServer``.
        view: The :class:`ViewModel` drawn.
        factor: The magnification shown at start [-].
    """

    url: str
    server: object
    view: ViewModel
    factor: float
    _gui: dict
    _nodes: list
    _stop: threading.Event
    _show: object
    _lock: object
    _thread: threading.Thread | None = None

    def seek(self, t: float) -> None:
        """Pause playback and show time ``t`` [s] (clipped to the run)."""
        t = float(np.clip(t, self.view.playback.t[0], self.view.playback.t[-1]))
        with self._lock:
            self._gui["play"].value = False
            self._gui["t"].value = t
            self._show()

    def set_factor(self, factor: float) -> None:
        """Show the deflections magnified by ``factor`` (clipped to the GUI's range) [-]."""
        with self._lock:
            self._gui["factor"].value = float(factor)
            self._show()

    def redraw(self) -> None:
        """Draw the slider's time and magnification now (the playback thread does it within 40 ms)."""
        self._show()

    def show_pair(self, visible: bool) -> None:
        """Show or hide the arms and the object (the grid and the labels stay)."""
        for node in self._nodes:
            node.visible = bool(visible)

    def stop(self) -> None:
        """Stop playback and the web server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with contextlib.redirect_stdout(io.StringIO()):  # "(viser) Server stopped"
            self.server.stop()


def _check_port(host: str, port, name: str, host_name: str = "host") -> int:
    """``port`` as an int in 1..65535 that ``host`` can bind now."""
    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) or not 1 <= port <= 65535:
        raise InvalidInputError(name, port, "an integer port from 1 to 65535")
    port = int(port)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise InvalidInputError(host_name, host, "an address this machine can listen on", str(exc)) from exc  # fmt: skip
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        if os.name == "posix":  # as the server will: a port left in TIME_WAIT is free
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(
                    f"{name} {port}: the port is in use on {host} (another `flexarm view`?); "
                    f"choose another {name}"
                ) from exc
            raise InvalidInputError(host_name, host, "an address this machine can listen on", str(exc)) from exc  # fmt: skip
    return port


def _add_scene(server, view: ViewModel) -> tuple[list, list]:
    """Ground, labels, camera, meshes and object; returns (rigid, bent) node lists."""
    lo, hi = view.bounds
    S = view.size
    server.scene.set_up_direction("+z")
    server.scene.configure_environment_map(None)  # nothing fetched from the network
    server.scene.configure_default_lights(
        cast_shadow=False
    )  # shadows: half the frame time in software GL
    server.scene.add_light_hemisphere(
        "/light", sky_color=(255, 255, 255), ground_color=(110, 110, 120), intensity=2.0
    )
    width = 2.0 * nice_number(max(hi[0] - lo[0], hi[1] - lo[1], 0.5 * S))
    centre = 0.5 * (lo + hi)
    cell = nice_number(width / 10)
    server.scene.add_grid(
        "/ground", width, width, cell_size=cell / 5, section_size=cell,
        cell_color=(150, 150, 150), section_color=(90, 90, 90),
        plane_color=(225, 228, 232), plane_opacity=1.0, position=(centre[0], centre[1], ground_height(lo, hi)),
    )  # fmt: skip
    for i, base in enumerate(view.bases):
        server.scene.add_label(
            f"/labels/arm{i + 1}", f"arm {i + 1}", position=(base[0], base[1], lo[2]),
            anchor="top-center", font_screen_scale=1.4,
        )  # fmt: skip
    mid = view.bases.mean(axis=0)
    perp = np.cross([0.0, 0.0, 1.0], view.bases[1] - view.bases[0])
    perp = perp if np.linalg.norm(perp) > 1e-9 else np.array([1.0, 0.0, 0.0])
    toward = perp if (centre - mid) @ perp >= 0 else -perp
    position, look_at = frame_camera(lo, hi, toward)
    server.initial_camera.position = tuple(position)
    server.initial_camera.look_at = tuple(look_at)
    server.initial_camera.up = (0.0, 0.0, 1.0)
    rigid, bent = [], []
    for m in view.meshes:
        b = view.bent.get(m.frame)
        if b is None:
            node = server.scene.add_mesh_simple(f"/pair/{m.name}", m.vertices, m.faces, color=m.color)  # fmt: skip
            rigid.append((m.frame, node))
            continue
        v, f, w = b.skin(m.vertices, m.faces)
        node = server.scene.add_mesh_skinned(
            f"/pair/{m.name}", v, f, color=m.color, skin_weights=w,
            bone_positions=b.rest_bones(), bone_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(w.T), 1)),
        )  # fmt: skip
        bent.append((b, node))
    return rigid, bent


def view_run(
    run_dir: str | Path,
    factor: float | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    speed: float = 1.0,
    block: bool = True,
    geometry: str = "visual",
    names: dict | None = None,
) -> RunViewer:
    """Show a run in the browser and play it back.

    Args:
        run_dir: Folder written by ``flexarm run``.
        factor: Magnification :math:`\\kappa` of the deflections [-]; ``None``:
            the run's default (:func:`~flexarm.control.viewer.scene.magnification_range`).
            Outside ``[1, factor_max]`` of the run it is refused.
        host: Address the server listens on.
        port: Its port (1-65535, free).
        speed: Playback speed (1 = real time) [-].
        block: Serve until interrupted (Ctrl-C), after printing the URL; else
            return the running viewer.
        geometry: ``"visual"`` (the URDF's visual meshes) or ``"collision"``
            (its collision shapes: coarser, quicker to load).
        names: How the caller calls ``factor``, ``host``, ``port`` and
            ``speed`` in messages (the CLI passes ``--factor``, ...).

    Raises:
        InvalidInputError: a bad argument, folder or playback file.
        PortInUseError: ``port`` is taken.
        URDFError: ``pair.urdf`` or a mesh cannot be read.
    """
    names = {k: k for k in ("factor", "host", "port", "speed")} | dict(names or {})
    if not isinstance(host, str) or not host:
        raise InvalidInputError(names["host"], host, "a host name or address")
    port = _check_port(host, port, names["port"], names["host"])
    speed = check_positive(names["speed"], speed)
    if factor is not None:
        factor = check_positive(names["factor"], factor)
    view = build_view_model(run_dir, geometry)
    if factor is None:
        factor = view.factor_default
    elif not 1.0 <= factor <= view.factor_max:
        raise InvalidInputError(
            names["factor"], factor, f"a magnification from 1 to {view.factor_max:g} for this run",
            f"its largest deflection, {1e3 * view.d_max:.3g} mm, shown at most at "
            f"{100 * MAX_FRACTION:g} % of the scene's {view.size:.2f} m",
        )  # fmt: skip
    viewer = _serve(view, host, port, names["port"], factor, speed)
    if block:  # pragma: no cover - interactive
        print(f"flexarm view: {viewer.url} (Ctrl-C to stop)", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        viewer.stop()
    return viewer


def _serve(view: ViewModel, host: str, port: int, port_name: str, factor: float, speed: float):
    """Start the server, draw the scene and the GUI, show the first sample and start playback.

    Args:
        view: The run to show.
        host: Address the server listens on.
        port: Its port (checked free).
        port_name: How the caller calls ``port`` in messages.
        factor: Magnification of the deflections at start [-].
        speed: Playback speed (1 = real time) [-].

    Returns:
        The running :class:`RunViewer`.

    Raises:
        PortInUseError: ``port`` was taken between the check and the start.
    """
    server = _start_server(host, port, port_name)
    rigid, bent = _add_scene(server, view)
    pb = view.playback
    box = server.scene.add_box("/pair/object", dimensions=tuple(pb.object_size), color=(235, 160, 30))  # fmt: skip
    gui = _add_gui(server, view, factor)
    lock = threading.RLock()
    draw = _drawer(server, view, gui, rigid, bent, box)

    def show() -> None:
        with lock:
            draw()

    stop = threading.Event()
    show()
    thread = threading.Thread(target=_loop, args=(stop, gui, pb.t, speed, show, lock), daemon=True)
    thread.name = "flexarm-view"
    thread.start()
    nodes = [n for _, n in rigid] + [n for _, n in bent] + [box]
    url = f"http://{host}:{server.get_port()}"
    return RunViewer(url, server, view, factor, gui, nodes, stop, show, lock, thread)


def _start_server(host: str, port: int, port_name: str):
    """A ``viser.ViserServer`` on ``host:port``, its banner silenced.

    Raises:
        PortInUseError: ``port`` was taken between the check and the start.
    """
    import viser

    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the URL is printed when ready
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if server.get_port() != port:  # taken between the check and the start
        server.stop()
        raise PortInUseError(f"{port_name} {port}: the port is in use on {host}")
    return server


def _add_gui(server, view: ViewModel, factor: float) -> dict:
    """The time slider, the play checkbox, the magnification and the run's caption.

    Args:
        server: The ``viser.ViserServer``.
        view: The run shown.
        factor: Magnification of the deflections at start [-].

    Returns:
        ``{"t": slider [s], "play": checkbox, "factor": number [-]}``.
    """
    pb = view.playback
    dt = float(pb.t[1] - pb.t[0]) if len(pb.t) > 1 else 1.0
    gui = {
        "t": server.gui.add_slider(
            "t [s]",
            min=float(pb.t[0]),
            max=float(max(pb.t[-1], pb.t[0] + dt)),
            step=dt,
            initial_value=float(pb.t[0]),
        ),
        "play": server.gui.add_checkbox("play", initial_value=True),
        "factor": server.gui.add_number(
            "deflection ×", initial_value=factor, min=1.0, max=view.factor_max, step=1.0
        ),
    }
    server.gui.add_markdown(
        f"**{pb.name}**  \nlargest deflection: {1e3 * view.d_max:.3g} mm "
        f"(magnification 1 to {view.factor_max:g}, default {view.factor_default:g})"
    )
    return gui


def _drawer(server, view: ViewModel, gui: dict, rigid: list, bent: list, box):
    """The function that draws the GUI's sample and magnification (if they changed).

    The links are drawn at the magnified configuration, the object at the true one.

    Args:
        server: The ``viser.ViserServer``.
        view: The run shown.
        gui: :func:`_add_gui`'s controls.
        rigid: ``[(frame id, mesh node)]`` of the rigid meshes.
        bent: ``[(BentLink, skinned mesh node)]`` of the flexible links.
        box: The object's node.

    Returns:
        A function of no arguments (not locked: the caller holds the viewer's lock).
    """
    pb = view.playback
    dt = float(pb.t[1] - pb.t[0]) if len(pb.t) > 1 else 1.0
    data, true = view.model.createData(), view.model.createData()
    shown = {"key": None}

    def draw() -> None:
        k = int(np.clip(np.searchsorted(pb.t, gui["t"].value - 1e-9 * dt), 0, len(pb.t) - 1))
        kappa = float(np.clip(gui["factor"].value, 1.0, view.factor_max))
        if shown["key"] == (k, kappa):
            return
        shown["key"] = (k, kappa)
        pin.framesForwardKinematics(
            view.model, data, exaggerate(pb.q[k], pb.e_idx_q, pb.e_rest, kappa)
        )
        pin.framesForwardKinematics(view.model, true, pb.q[k])
        with server.atomic():
            for fid, node in rigid:
                node.position, node.wxyz = data.oMf[fid].translation, _wxyz(data.oMf[fid].rotation)
            for b, node in bent:
                M = data.oMf[b.root]
                node.position, node.wxyz = M.translation, _wxyz(M.rotation)
                pos, wxyz = b.bones(data)
                for bone, p, r in zip(node.bones, pos, wxyz, strict=True):
                    bone.position, bone.wxyz = p, r
            M = view.object_pose(k, true)
            box.position, box.wxyz = M.translation, _wxyz(M.rotation)

    return draw


def _loop(stop, gui, t, speed, show, lock) -> None:
    """Advance the time slider while ``play`` is ticked (looping), redraw on change."""
    start, t0 = time.monotonic(), float(gui["t"].value)
    while not stop.is_set():
        with lock:
            if gui["play"].value:
                now = t0 + speed * (time.monotonic() - start)
                if now > t[-1]:
                    start, t0, now = time.monotonic(), float(t[0]), float(t[0])
                gui["t"].value = float(now)
            else:
                start, t0 = time.monotonic(), float(gui["t"].value)
            show()
        stop.wait(0.04)
