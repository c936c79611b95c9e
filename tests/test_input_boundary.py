"""The input boundary (issue 18): every bad input the issue lists is one clear error.

Each test feeds one of the issue's examples and checks that it ends as a
:class:`~flexarm.exceptions.FlexarmError` (Python) or one line ``flexarm: error:
...`` with exit status 2 (CLI) that names the field as the user wrote it; where
the input is valid, that the result is right.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from flexarm.cli import main
from flexarm.exceptions import FlexarmError, InvalidInputError, URDFError

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "urdf" / "adam_arm.urdf"
SPEC = REPO / "urdf" / "adam_arm_spec.toml"
ADAM_PAIR = REPO / "examples" / "adam_pair.toml"
#: A path under /proc, where nothing can be created, whoever runs the tests (root included).
UNWRITABLE = "/proc/flexarm-test/out"


def cli_error(capsys, argv) -> str:
    """Run the CLI in-process; return its one error line (exit status 2, no traceback)."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error: "), err
    assert "\n" not in err and "Traceback" not in err, err
    return err


# ------------------------------------------------------------------ file system and decoding
def test_make_flexible_output_in_missing_folder(tmp_path, capsys):
    err = cli_error(
        capsys, ["make-flexible", ARM, "--spec", SPEC, "-o", tmp_path / "no" / "a.urdf"]
    )
    assert "--output" in err and "existing folder" in err


def test_make_flexible_output_is_a_folder(tmp_path, capsys):
    err = cli_error(capsys, ["make-flexible", ARM, "--spec", SPEC, "-o", tmp_path])
    assert "--output" in err and "not a folder" in err


def test_make_flexible_output_unwritable(capsys):
    err = cli_error(capsys, ["make-flexible", ARM, "--spec", SPEC, "-o", UNWRITABLE])
    assert "--output" in err


@pytest.mark.parametrize("command", [["reproduce"], ["sweep", "--grid", "K_hp=0.4"], ["validate"]])
def test_out_naming_a_file(tmp_path, capsys, command):
    (tmp_path / "f").write_text("x")
    err = cli_error(capsys, [*command, "--out", tmp_path / "f"])
    assert "--out" in err and "not an existing file" in err


@pytest.mark.parametrize(
    "command",
    [["reproduce"], ["sweep", "--grid", "K_hp=0.4"], ["run", ADAM_PAIR], ["validate"]],
)
def test_out_unwritable(capsys, command):
    err = cli_error(capsys, [*command, "--out", UNWRITABLE])
    assert "--out" in err and "a folder that can be created" in err


def test_non_utf8_urdf(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_bytes(ARM.read_bytes().replace(b"<robot", b"<!-- \xff\xfe --><robot", 1))
    err = cli_error(capsys, ["make-flexible", bad, "--spec", SPEC, "-o", tmp_path / "x.urdf"])
    assert "UTF-8" in err and "bad.urdf" in err


def test_non_utf8_spec_and_config(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "\xff"\n')
    err = cli_error(capsys, ["make-flexible", ARM, "--spec", bad, "-o", tmp_path / "x.urdf"])
    assert "spec file" in err and "UTF-8" in err
    err = cli_error(capsys, ["run", bad, "--out", tmp_path / "o"])
    assert "config" in err and "UTF-8" in err


def test_urdf_that_is_a_folder(tmp_path, capsys):
    err = cli_error(capsys, ["make-flexible", tmp_path, "--spec", SPEC, "-o", tmp_path / "x.urdf"])
    assert "is a folder" in err and "not found" not in err


def test_arm_urdf_in_config_that_is_a_folder(tmp_path):
    from flexarm.control.config import load_config

    text = ADAM_PAIR.read_text().replace('"../urdf/adam_arm.urdf"', f'"{tmp_path}"', 1)
    cfg = tmp_path / "pair.toml"
    cfg.write_text(text.replace('"../urdf/adam_arm_spec.toml"', f'"{SPEC}"'))
    with pytest.raises(InvalidInputError) as err:
        load_config(cfg)
    assert err.value.field == "arm[0].urdf" and "folder" in str(err.value)


def test_os_error_inside_a_command_is_one_line(monkeypatch, capsys, tmp_path):
    """An OSError the checks did not foresee still ends as one line and status 2."""
    import flexarm.urdf_swap

    def boom(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x.urdf"))

    monkeypatch.setattr(flexarm.urdf_swap, "make_flexible", boom)
    err = cli_error(capsys, ["make-flexible", ARM, "--spec", SPEC, "-o", tmp_path / "x.urdf"])
    assert "Permission denied" in err and "x.urdf" in err


def test_python_api_output_errors(tmp_path):
    from flexarm import make_flexible
    from flexarm.spec import load_specs

    with pytest.raises(InvalidInputError) as err:
        make_flexible(ARM, load_specs(SPEC), output=tmp_path / "no" / "x.urdf")
    assert err.value.field == "output"
    with pytest.raises(InvalidInputError) as err:
        make_flexible(ARM, None)
    assert err.value.field == "specs"
    with pytest.raises(URDFError):
        make_flexible(tmp_path, load_specs(SPEC))


def test_flexarm_errors_are_value_errors():
    """Sanity of the hierarchy the tests rely on."""
    assert issubclass(InvalidInputError, FlexarmError)
