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

    from flexarm.control.config.loader import load_config

    text = ADAM_PAIR.read_text()
    urdf = '"flexarm:urdf/adam_arm.urdf"'
    assert urdf in text  # the example's first arm, replaced by a folder
    cfg = tmp_path / "pair.toml"
    cfg.write_text(text.replace(urdf, f'"{tmp_path}"', 1))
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


# ------------------------------------------------------------------ sizes before allocation
GiB = 2**30


@pytest.fixture
def memory_8gib(monkeypatch):
    """The machine's available memory pinned to 8 GiB, so the refusals do not depend on it."""
    import flexarm.sizes

    monkeypatch.setattr(flexarm.sizes, "available_memory", lambda: 8 * GiB)


def test_data_bytes_is_the_cubic_tensors_of_pinocchio_data():
    """64 nv^3 (eight nv^3 tensors of doubles) dominates once nv is in the hundreds."""
    from flexarm.sizes import data_bytes

    for nv in (126, 246, 726):
        assert 64 * nv**3 <= data_bytes(nv) <= 1.2 * 64 * nv**3


def test_segments_1000_refused_before_pinocchio(capsys):
    err = cli_error(capsys, ["reproduce", "--model", "precise", "--segments", 1000, "--quiet"])
    assert "--segments" in err and "<= 200" in err


@pytest.mark.parametrize("segments", [60, 100, 200])
def test_segments_too_large_for_memory(memory_8gib, segments, capsys):
    from flexarm.adam.system import adam_system

    with pytest.raises(InvalidInputError) as err:
        adam_system(model="precise", segments=segments)
    assert err.value.field == "segments"
    assert "GiB" in str(err.value) and "8 GiB available" in str(err.value)
    err = cli_error(capsys, ["modes", "--model", "precise", "--segments", segments])
    assert "--segments" in err and "8 GiB available" in err


def test_nv_estimate_matches_the_built_pair():
    """The refusal's nv is the pair's (paper: 2 per link, precise: 3 per segment)."""
    from flexarm.adam.system import adam_system
    from flexarm.sizes import check_pair_size

    for model, segments in (("paper", 10), ("precise", 2)):
        nv = adam_system(model=model, segments=segments).nv
        estimate = check_pair_size("segments", model, segments)
        assert nv <= estimate <= nv + 4  # +1 torsion coordinate per link at most


def test_tiny_steps_refused():
    from flexarm.control import Experiment

    with pytest.raises(InvalidInputError) as err:
        Experiment(control_period=1e-9, physics_step=1e-9, duration=0.3)
    assert err.value.field == "control_period"


def test_long_run_refused_with_estimate(memory_8gib, adam_pair):
    from flexarm.control import Experiment, run_experiment

    exp = Experiment(duration=1e8)  # 1e11 steps: within max_steps=1e12, beyond any memory
    with pytest.raises(InvalidInputError) as err:  # the cost first: its estimate
        run_experiment(adam_pair, "paper", exp)
    assert err.value.field == "duration" and "--max-steps" in str(err.value)
    with pytest.raises(InvalidInputError) as err:  # allowed that long: the record's memory
        run_experiment(adam_pair, "paper", exp, max_steps=1e12)
    assert err.value.field == "duration" and "GiB available" in str(err.value)


@pytest.mark.parametrize(
    "grid, field",
    [
        (["K_hp=0:1:1000000000"], "grid"),
        (["K_hp=0:1:3000", "K_zp=1:9:3000"], "grid"),
        (["K_hp=0:inf:3"], "grid"),
        (["K_hp=nan"], "K_hp"),
    ],
)
def test_grid_sizes_checked_before_allocation(tmp_path, grid, field):
    from flexarm.control.sweep import run_sweep

    with pytest.raises(InvalidInputError) as err:
        run_sweep(grid, tmp_path, progress=False)
    assert err.value.field == field


# ------------------------------------------------------------------ fields named as written
@pytest.fixture(scope="module")
def adam_pair():
    from flexarm.adam.system import adam_system

    return adam_system()


def _adam_config(tmp_path, **task):
    """The shipped ADAM configuration with ``[task]`` keys replaced (TOML values)."""
    import re

    text = re.sub(
        r'(?m)^(urdf|spec) = "(\.\./|flexarm:)urdf/', rf'\1 = "{REPO}/urdf/', ADAM_PAIR.read_text()
    )
    for key, value in task.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
        assert n == 1, key
    path = tmp_path / "pair.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "key, value",
    [
        ("duration", "-1"),
        ("duration", "nan"),
        ("duration", "inf"),
        ("duration", '"6"'),
        ("duration", "0"),
        ("internal_force", '"ten"'),
        ("baumgarte_beta", "-1"),
        ("motion_duration", "0"),
        ("K_hp", "1e300"),
    ],
)
def test_config_task_fields_named(tmp_path, key, value):
    from flexarm.control.config.loader import load_config

    with pytest.raises(InvalidInputError) as err:
        load_config(_adam_config(tmp_path, **{key: value}))
    assert err.value.field == f"task.{key}"


def test_hand_frame_typo_named_with_candidates(tmp_path, capsys):
    path = _adam_config(tmp_path)
    path.write_text(path.read_text().replace('hand = "grasp"', 'hand = "grsap"', 1))
    err = cli_error(capsys, ["run", path, "--out", tmp_path / "out", "--quiet"])
    assert "arm[0].hand" in err and "'grsap'" in err and "did you mean 'grasp'" in err
    assert "arm1_" not in err and "hand_frames" not in err


@pytest.mark.parametrize(
    "entry, field",
    [
        ({"length": 1e300}, "link[0].length"),
        ({"length": 1e-300}, "link[0].length"),
        ({"segments": float("nan")}, "link[0].segments"),
        ({"EI": 1e308}, "link[0].EI"),
        ({"EI": 1e12, "length": 1e-4}, "link[0].EI"),
        ({"length": "0.359"}, "link[0].length"),
        ({"mass": True}, "link[0].mass"),
    ],
)
def test_spec_fields_named(entry, field):
    from flexarm.exceptions import InvalidSpecError
    from flexarm.spec import specs_from_dicts

    data = {"link": "link3", "length": 0.359, "EI": 288.1, **entry}
    with pytest.raises(InvalidSpecError) as err:
        specs_from_dicts([data], source="link")
    assert err.value.field == field


def test_spec_ei_1e308_cli_exit_2(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('[[link]]\nlink = "link3"\nlength = 0.359\nEI = 1e308\n')
    err = cli_error(capsys, ["make-flexible", ARM, "--spec", spec, "-o", tmp_path / "x.urdf"])
    assert "link[0].EI" in err
    assert not (tmp_path / "x.urdf").exists()


@pytest.mark.parametrize(
    "fields, name",
    [
        ({"duration": -1}, "duration"),
        ({"duration": float("nan")}, "duration"),
        ({"duration": float("inf")}, "duration"),
        ({"duration": "6"}, "duration"),
        ({"duration": 0}, "duration"),
        ({"internal_force": "ten"}, "internal_force"),
        ({"baumgarte_beta": -1}, "baumgarte_beta"),
        ({"motion_duration": -3}, "motion_duration"),
        ({"foo": 1}, "foo"),
        ({"gravity_compensation": "yes"}, "gravity_compensation"),
        ({"motion_direction": (0, 0, 0)}, "motion_direction"),
    ],
)
def test_experiment_fields_named(fields, name):
    from flexarm.control import Experiment

    with pytest.raises(InvalidInputError) as err:
        Experiment(**fields)
    assert err.value.field == name


def test_wrong_types_in_the_python_api(adam_pair):
    import numpy as np

    from flexarm.control import run_experiment
    from flexarm.integrator import SemiImplicitEuler
    from flexarm.state import SystemState

    cases = [
        (lambda: SystemState(None), "system"),
        (lambda: run_experiment(adam_pair, experiment="fast"), "experiment"),
        (lambda: run_experiment("adam"), "system"),
        (lambda: run_experiment(adam_pair, law=3), "law"),
        (lambda: SemiImplicitEuler(None, 1e-3), "system"),
    ]
    q0 = adam_pair.q0
    for bad in (np.stack([q0, q0]), q0 + 0j, np.full(q0.size, 1e300), q0.astype(str)):
        cases.append((lambda b=bad: SystemState(adam_pair, b), "q"))
    cases.append((lambda: SystemState(adam_pair, q0, np.full(adam_pair.nv, 1e300)), "v"))
    for call, field in cases:
        with pytest.raises(InvalidInputError) as err:
            call()
        assert err.value.field == field


def test_absurd_torque_solver_error_names_the_input(adam_pair):
    import numpy as np

    from flexarm.exceptions import SolverError
    from flexarm.integrator import SemiImplicitEuler
    from flexarm.kkt import KKTSolver
    from flexarm.state import SystemState

    # The default step solves its KKT system directly (no iterations that can fail);
    # ProxSuite's iterative solve does not reach its tolerance at 1e12 N m.
    state = SystemState(adam_pair)
    with pytest.raises(SolverError) as err:
        SemiImplicitEuler(adam_pair, 1e-3, solver=KKTSolver()).step(state, tau=np.full(6, 1e12))
    assert "|tau| = 1e+12" in str(err.value)


# ------------------------------------------------------------------ loaded URDFs validated
FLEX = REPO / "urdf" / "adam_arm_flex.urdf"


def _edited(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def _first_spring_stiffness(text: str) -> str:
    import re

    return re.search(r'<spring [^>]*stiffness="([^"]+)"', text).group(0)


@pytest.mark.parametrize("value", ["nan", "-5", "inf", "abc"])
def test_flexarm_spring_data_refused(value):
    from flexarm.model import FlexibleModel

    text = FLEX.read_text()
    spring = _first_spring_stiffness(text)
    bad = spring.rsplit('stiffness="', 1)[0] + f'stiffness="{value}"'
    with pytest.raises(URDFError) as err:
        FlexibleModel.from_urdf(_edited(text, spring, bad))
    assert "stiffness" in str(err.value) and value in str(err.value)


@pytest.mark.parametrize(
    "old, new, words",
    [
        ('<mass value="', '<mass value="abc', ["mass", "abc"]),
        ('<mass value="', '<mass value="-', ["mass", ">= 0"]),
        ('ixx="', 'ixx="nan', ["ixx"]),
        ('ixx="', 'ixx="-', ["positive semi-definite"]),
    ],
)
def test_masses_and_inertias_refused(old, new, words):
    from flexarm.model import FlexibleModel
    from flexarm.urdf_read import load_rigid_urdf

    text = _edited(ARM.read_text(), old, new)
    for load in (FlexibleModel.from_urdf, load_rigid_urdf):
        with pytest.raises(URDFError) as err:
            load(text)
        assert all(w in str(err.value) for w in words), str(err.value)


def test_axial_only_inertia_loads():
    """(0, 0, I): not a rigid body's moments, but what flexarm's torsion models write."""
    import re

    from flexarm.model import FlexibleModel

    text = ARM.read_text()
    inertia = re.search(r"<inertia [^>]*/>", text).group(0)
    axial = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="3e-6"/>'
    assert FlexibleModel.from_urdf(text.replace(inertia, axial, 1)).model.nv > 0


def test_joint_to_missing_child_refused(tmp_path, capsys):
    import re

    text = ARM.read_text()
    child = re.search(r'<child link="([^"]+)"/>', text).group(0)
    bad = tmp_path / "bad.urdf"
    bad.write_text(text.replace(child, '<child link="nowhere"/>', 1))
    err = cli_error(capsys, ["make-flexible", bad, "--spec", SPEC, "-o", tmp_path / "x.urdf"])
    assert "'nowhere'" in err and "names no link" in err
    assert not (tmp_path / "x.urdf").exists()


# ------------------------------------------------------------------ no silent nonsense
def test_deflection_range_closed_form(adam_pair):
    """Paper links: the tip deflection is the prismatic coordinate itself."""
    import numpy as np

    from flexarm.deflection_range import SMALL_DEFLECTION, deflection_ratio, deflection_warning

    fm = adam_pair.fmodel
    spring = fm.springs[0]
    length = next(s.length for s in fm.links if s.link == spring.link)
    for fraction in (0.5 * SMALL_DEFLECTION, 1.5 * SMALL_DEFLECTION):
        q = adam_pair.q0.copy()
        q[spring.idx_q] = spring.rest + fraction * length
        ratio, link, l_link = deflection_ratio(fm, np.stack([adam_pair.q0, q]))
        assert (link, l_link) == (spring.link, length)
        assert ratio == pytest.approx(fraction, rel=1e-12)
        message = deflection_warning(fm, np.stack([adam_pair.q0, q]))
        assert bool(message) is (fraction > SMALL_DEFLECTION)


def test_soft_link_run_warns_in_cli_and_result(tmp_path, capsys):
    """EI = 1e-3 N m^2 (issue 18: a 265 m tip deflection written silently)."""
    spec = tmp_path / "soft.toml"
    spec.write_text(SPEC.read_text().replace("EI = 288.1 ", "EI = 1e-3 "))
    import re

    text = re.sub(r'(?m)^spec = "[^"]*"', f'spec = "{spec}"', ADAM_PAIR.read_text())
    text = re.sub(r'(?m)^urdf = "(\.\./|flexarm:)urdf/', f'urdf = "{REPO}/urdf/', text)
    text = text.replace("duration = 6.0", "duration = 0.3")
    cfg = tmp_path / "soft_pair.toml"
    cfg.write_text(text.replace("motion_duration = 3.0", "motion_duration = 0.3"))
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if "small-deflection range" in x]
    assert len(lines) == 1 and lines[0].startswith("flexarm: warning: link 'arm")
    assert "Traceback" not in err


# ------------------------------------------------------------------ unclear messages
@pytest.mark.parametrize("address", ["notanaddress", "tcp://host", "tcp://127.0.0.1:99999"])
def test_malformed_scheduler_address_named_at_once(tmp_path, capsys, address):
    err = cli_error(
        capsys, ["sweep", "--grid", "K_hp=0.4", "--scheduler", address, "--out", tmp_path]
    )
    assert "scheduler" in err and "scheme://host:port" in err and "within" not in err


def test_refused_scheduler_is_one_line_without_traceback(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv = ["sweep", "--grid", "K_hp=0.4", "--scheduler", f"tcp://127.0.0.1:{port}"]
    err = cli_error(capsys, [*argv, "--out", tmp_path])
    assert "refused" in err.lower()


@pytest.mark.parametrize(
    "old, new, words",
    [
        ('effort="', 'effort="abc', ["effort"]),
        ('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 0 0"/>', ["axis", "zero"]),
        ('type="revolute"', 'type="hinge"', ["type='hinge'"]),
    ],
)
def test_other_urdf_attributes_refused_before_urdfdom(capfd, old, new, words):
    from flexarm.model import FlexibleModel

    with pytest.raises(URDFError) as err:
        FlexibleModel.from_urdf(_edited(FLEX.read_text(), old, new))
    assert all(w in str(err.value) for w in words), str(err.value)
    assert "urdf_parser" not in capfd.readouterr().err
