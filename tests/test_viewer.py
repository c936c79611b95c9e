"""3-D view: served headless on a free localhost port, checked over HTTP, stopped."""

from __future__ import annotations

import socket
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from flexarm import InvalidInputError
from flexarm.control.pair import run_pair
from flexarm.control.viewer import exaggerate, view_run

pytest.importorskip("viser")

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A few samples of the ADAM pair (primitive visuals: quick to load; the Panda's meshes
    load the same way, through the package folders the run records)."""
    out = tmp_path_factory.mktemp("adam_run")
    run_pair(REPO / "examples" / "adam_pair.toml", out, duration=0.06)
    return out


def test_exaggerate():
    q = np.array([0.3, 0.01, -0.02, 0.5])
    shown = exaggerate(q, np.array([1, 2]), np.array([0.0, -0.01]), 10.0)
    np.testing.assert_allclose(shown, [0.3, 0.1, -0.11, 0.5])


def test_view_serves_and_stops(run_dir):
    port = _free_port()
    viewer = view_run(run_dir, factor=50.0, port=port, block=False)
    try:
        page = None
        for _ in range(50):
            try:
                with urllib.request.urlopen(viewer.url, timeout=5) as resp:
                    page = (resp.status, resp.read())
                break
            except (urllib.error.URLError, ConnectionError):
                time.sleep(0.1)
        assert page is not None and page[0] == 200 and b"<html" in page[1].lower()
        assert viewer.url == f"http://127.0.0.1:{port}"
    finally:
        viewer.stop()
    assert not viewer._thread.is_alive()
    time.sleep(0.2)
    with pytest.raises((urllib.error.URLError, ConnectionError)):
        urllib.request.urlopen(viewer.url, timeout=2)


def test_view_needs_a_run_dir(tmp_path):
    with pytest.raises(InvalidInputError, match="flexarm run"):
        view_run(tmp_path, block=False)
