"""Issue 30's second sweep of the input boundary: the examples the other test modules do not hold.

Files: tests/test_input_files.py; numbers and nesting: tests/test_input_numbers.py;
URDF plausibility: tests/test_urdf_check.py; physical plausibility:
tests/test_plausibility.py; the run's cost: tests/test_run_cost.py; gains
and targets: tests/test_run_diagnosis.py; users' laws: tests/test_user_law.py;
the QP law: tests/test_option_checks.py. Here: the tracebacks and unclear
answers of the library and the CLI that remain, and the sweep's hangs. Every
potentially hanging case runs under a timeout.
"""

from __future__ import annotations

import http.server
import socketserver
import threading
from pathlib import Path

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.exceptions import InvalidInputError, InvalidSpecError

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "urdf" / "adam_arm.urdf"
SPEC = REPO / "urdf" / "adam_arm_spec.toml"
ADAM_PAIR = REPO / "examples" / "adam_pair.toml"


def _one_line(argv, capsys) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def test_a_spec_with_an_unknown_keyword_is_named():
    from flexarm.spec import FlexibleLinkSpec

    with pytest.raises(InvalidSpecError) as err:
        FlexibleLinkSpec("link3", 0.3, 100.0, colour="red")
    assert err.value.field == "colour" and "a field of FlexibleLinkSpec" in str(err.value)


def test_forward_dynamics_of_nothing_is_named():
    from flexarm.dynamics import forward_dynamics

    with pytest.raises(InvalidInputError) as err:
        forward_dynamics(None, np.zeros(6), np.zeros(6))
    assert err.value.field == "state"


def test_a_playback_with_a_1e300_object_is_refused(tmp_path):
    from flexarm.control.config.pair import run_pair
    from flexarm.control.viewer.playback import load_playback

    run_pair(ADAM_PAIR, tmp_path / "run", duration=0.03)
    path = tmp_path / "run" / "playback.npz"
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    data["object_size"] = np.array([1e300, 0.1, 0.1])
    np.savez(path, **data)
    with pytest.raises(InvalidInputError, match=r"object_size.*above 1e"):
        load_playback(tmp_path / "run")


def test_modes_json_empty_is_refused(capsys):
    assert "--json" in _one_line(["modes", "--json", ""], capsys)


def test_placement_5_is_blamed_on_placement(tmp_path, capsys):
    cfg = tmp_path / "p.toml"
    cfg.write_text(ADAM_PAIR.read_text().replace('placement = "between_hands"', "placement = 5", 1))
    err = _one_line(["run", cfg, "--out", tmp_path / "o"], capsys)
    assert "object.placement: got 5" in err


def test_make_flexible_takes_the_example_robot_data_prefix(tmp_path, capsys):
    """The prefix configuration files accept (``docs/flexible-links.md``'s UR5 example)."""
    spec = tmp_path / "ur5.toml"
    spec.write_text(
        'model = "beam"\n[[link]]\nlink = "upper_arm_link"\nlength = 0.4\nEI = 2e5\n'
        "diameter = 0.08\ninner_diameter = 0.07\n"
    )
    out = tmp_path / "ur5_flex.urdf"
    urdf = "example-robot-data:ur_description/urdf/ur5_robot.urdf"
    assert main(["make-flexible", urdf, "--spec", str(spec), "-o", str(out)]) == 0
    assert "upper_arm_link_tip" in out.read_text()
    # A solid rod of 0.08 m is heavier than the link: the refusal names the ways out.
    spec.write_text(spec.read_text().replace("inner_diameter = 0.07\n", ""))
    err = _one_line(["make-flexible", urdf, "--spec", spec, "-o", out], capsys)
    assert "inner_diameter" in err and "mass_per_length" in err


def test_the_kernels_springs_follow_the_model():
    """``StepKernel(beam2 with torsion, 1 ms)`` steps (implicit springs) and the explicit limit is named."""
    from flexarm.adam.system import adam_system
    from flexarm.integrator import highest_spring_frequency
    from flexarm.kernel import AVAILABLE, StepKernel

    if not AVAILABLE:
        pytest.skip("no compiled kernel here")
    system = adam_system(model="beam2", torsion=True)
    dt = 1e-3
    kern = StepKernel(system, dt)
    period = kern.advance(15)  # one control period; failed in the first before
    assert np.isfinite(period.closure_max)
    limit = 2.0 / highest_spring_frequency(system)
    assert dt > limit  # the explicit step would be unstable: refused, naming its limit
    with pytest.raises(InvalidInputError) as err:
        StepKernel(system, dt, implicit_springs=False)
    assert err.value.field == "dt" and f"{limit:.3g} s" in str(err.value)


def test_a_sweep_grid_from_an_endless_iterator_is_refused(bounded):
    import itertools

    from flexarm.control.sweep.grid import MAX_GRID_POINTS, GridAxis

    with pytest.raises(InvalidInputError, match=f"more than {MAX_GRID_POINTS}"):
        bounded(lambda: GridAxis("K_hp", itertools.count(0.1)))


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # no lines of the server's own in the test output
        pass


def test_a_scheduler_address_that_speaks_http_is_refused_not_awaited(tmp_path, bounded):
    from flexarm.control.sweep.driver import connect

    with socketserver.TCPServer(("127.0.0.1", 0), _Quiet) as server:
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        try:
            with pytest.raises(InvalidInputError) as err:
                bounded(lambda: connect(address, timeout=2.0))
        finally:
            server.shutdown()
    assert err.value.field == "scheduler" and "not Dask" in str(err.value)


def test_a_point_out_of_memory_is_a_row(monkeypatch):
    from flexarm.control.sweep import runner
    from flexarm.control.sweep.runner import make_point, run_point

    def oom(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(runner, "run_experiment", oom)
    result = run_point(make_point({"K_hp": 0.4}))
    assert not result.metrics.stable and "out of memory" in result.metrics.reason


def test_the_sweep_journal_is_read_as_a_regular_file(tmp_path):
    """A FIFO as the journal is refused at once; a line nested thousands deep is skipped."""
    import os
    import warnings

    from flexarm.control.sweep.store import JOURNAL_NAME, Journal
    from flexarm.exceptions import FlexarmWarning

    fifo_dir = tmp_path / "fifo"
    fifo_dir.mkdir()
    os.mkfifo(fifo_dir / JOURNAL_NAME)
    done = {}

    def load():
        try:
            Journal(fifo_dir).load()
        except InvalidInputError as exc:
            done["error"] = exc

    thread = threading.Thread(target=load, daemon=True)
    thread.start()
    thread.join(30.0)
    if thread.is_alive():  # release a reader stuck in open() before failing
        os.close(os.open(fifo_dir / JOURNAL_NAME, os.O_WRONLY | os.O_NONBLOCK))
    assert not thread.is_alive() and "FIFO" in str(done["error"])
    deep = tmp_path / "deep"
    deep.mkdir()
    (deep / JOURNAL_NAME).write_bytes(b"[" * 100000 + b"]" * 100000 + b"\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert Journal(deep).load() == {}
    assert any(
        issubclass(w.category, FlexarmWarning) and "nested too deep" in str(w.message)
        for w in caught
    )
