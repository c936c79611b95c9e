"""The one opener of every input file (flexarm.input_files): regular files within a limit.

Issue 30's file class: a FIFO (or any non-regular file) given as URDF, spec or
configuration hung the command (opening a FIFO for reading blocks until a
writer comes); a spec file with a UTF-8 byte-order mark was refused; a valid
60 MB URDF was refused ("Comment too big found"). Each case runs in a thread
that must end within :data:`WITHIN` seconds: a hang fails the test instead
of hanging the suite (the thread is a daemon, and the FIFO is opened for
writing afterwards so that a reader stuck in ``open`` is released).
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexarm.cli import main
from flexarm.exceptions import FlexarmError, InvalidInputError, InvalidSpecError, URDFError
from flexarm.input_files import FILE_LIMITS, field_error, read_file_bytes, read_text

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "urdf" / "adam_arm.urdf"
SPEC = REPO / "urdf" / "adam_arm_spec.toml"
ADAM_PAIR = REPO / "examples" / "adam_pair.toml"
#: Longest any refusal may take [s]: a stat and a message (generous for a loaded machine).
WITHIN = 30.0


def finishes(call, fifo: Path | None = None):
    """``call()``'s result or exception; fails if it does not return within :data:`WITHIN`."""
    out = {}

    def run():
        try:
            out["value"] = call()
        except BaseException as exc:
            out["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(WITHIN)
    hung = thread.is_alive()
    if hung and fifo is not None:  # release a reader blocked in open()
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        thread.join(5.0)
    assert not hung, f"{call} did not return within {WITHIN} s (a hang)"
    if "error" in out:
        raise out["error"]
    return out.get("value")


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


def _cli(argv, capsys) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error: ") and "\n" not in err, err
    return err


@pytest.mark.parametrize(
    "argv",
    [
        ["make-flexible", "{fifo}", "--spec", SPEC, "-o", "{out}"],
        ["make-flexible", ARM, "--spec", "{fifo}", "-o", "{out}"],
        ["run", "{fifo}", "--out", "{dir}"],
        ["view", "{fifo_dir}"],
    ],
    ids=["urdf", "spec", "config", "playback"],
)
def test_a_fifo_is_refused_without_being_opened(argv, fifo, tmp_path, capsys):
    if argv[0] == "view":  # a run folder whose playback.npz is a FIFO
        run_dir = tmp_path / "run"
        run_dir.mkdir()
        os.mkfifo(run_dir / "playback.npz")
        (run_dir / "pair.urdf").write_text(ARM.read_text())
        fifo = run_dir / "playback.npz"
    values = {
        "fifo": fifo,
        "out": tmp_path / "x.urdf",
        "dir": tmp_path / "o",
        "fifo_dir": tmp_path / "run",
    }
    args = [str(a).format(**values) for a in argv]
    err = finishes(lambda: _cli(args, capsys), fifo)
    assert "FIFO" in err and "refused without reading it" in err


@pytest.mark.parametrize("reader", ["urdf", "spec", "config"])
def test_a_character_device_is_refused(reader):
    """``/dev/zero`` never ends: refused by what it is, before a byte is read."""
    from flexarm.control.config.loader import load_config
    from flexarm.spec import load_specs
    from flexarm.urdf_read import read_urdf_text

    call = {"urdf": read_urdf_text, "spec": load_specs, "config": load_config}[reader]
    with pytest.raises(FlexarmError, match="character device"):
        finishes(lambda: call(Path("/dev/zero")))


def test_a_file_above_the_limit_is_refused_before_it_is_read(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:  # sparse: no disk written
        fh.truncate(FILE_LIMITS["toml"] + 1)
    with pytest.raises(InvalidInputError) as err:
        read_text(big, field_error("config", big, "a TOML configuration file"), FILE_LIMITS["toml"])
    assert err.value.field == "config" and "more than the limit 16.0 MiB" in str(err.value)


def test_a_spec_file_with_a_byte_order_mark_is_read(tmp_path):
    from flexarm.spec import load_specs

    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + SPEC.read_bytes())
    assert load_specs(bom) == load_specs(SPEC)


def test_a_60_mb_urdf_is_valid(tmp_path, capsys):
    """A URDF with a 60 MB comment (libxml2's default refuses text nodes above 10 MB)."""
    text = ARM.read_text()
    head = text.index(">", text.index("<robot")) + 1
    big = tmp_path / "big.urdf"
    big.write_text(text[:head] + "<!-- " + "x" * (60 * 2**20) + " -->" + text[head:])
    out_big, out = tmp_path / "big_flex.urdf", tmp_path / "flex.urdf"
    assert main(["make-flexible", str(big), "--spec", str(SPEC), "-o", str(out_big)]) == 0
    assert main(["make-flexible", str(ARM), "--spec", str(SPEC), "-o", str(out)]) == 0
    assert out_big.read_text() == out.read_text()  # the comment is no data
    assert "Comment too big" not in capsys.readouterr().err


def test_urdf_messages_name_the_file(tmp_path):
    from flexarm.urdf_read import read_urdf_text

    with pytest.raises(URDFError, match="is a folder, not a URDF file"):
        read_urdf_text(tmp_path)
    with pytest.raises(URDFError, match="not found"):
        read_urdf_text(tmp_path / "none.urdf")


def test_make_flexible_never_overwrites_its_input(tmp_path, capsys):
    from flexarm.spec import load_specs
    from flexarm.urdf_swap import make_flexible

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM.read_text())
    before = urdf.read_bytes()
    err = _cli(["make-flexible", urdf, "--spec", SPEC, "-o", urdf], capsys)
    assert "--output" in err and "other than the input" in err
    with pytest.raises(InvalidInputError) as exc:
        make_flexible(urdf, load_specs(SPEC), output=urdf)
    assert exc.value.field == "output"
    assert urdf.read_bytes() == before


# ----------------------------------------------------------------- property: any file
KINDS = st.sampled_from(["regular", "fifo", "folder", "missing", "symlink", "large", "bom"])


@settings(max_examples=30)  # the rest: conftest's profile
@given(kind=KINDS, payload=st.binary(max_size=64))
def test_any_path_is_read_or_refused_at_once(tmp_path_factory, kind, payload):
    """Whatever the path is, the opener returns its bytes or raises a FlexarmError, promptly."""
    d = tmp_path_factory.mktemp("f")
    path = d / "input"
    limit = 1024
    if kind in ("regular", "symlink", "bom"):
        target = d / "target"
        target.write_bytes((b"\xef\xbb\xbf" if kind == "bom" else b"") + payload)
        if kind == "symlink":
            path.symlink_to(target)
        else:
            path = target
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "large":
        path.write_bytes(b"x" * (limit + 1))
    fail = field_error("input", path, "a test file", InvalidSpecError)
    try:
        data = finishes(
            lambda: read_file_bytes(path, fail, limit), path if kind == "fifo" else None
        )
    except InvalidSpecError as exc:
        assert kind in ("fifo", "folder", "missing", "large"), (kind, exc)
        assert exc.field == "input"
        return
    assert kind in ("regular", "symlink", "bom")
    assert data == (b"\xef\xbb\xbf" if kind == "bom" else b"") + payload
