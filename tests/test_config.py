"""Pairs from configuration files: every shipped example runs and meets its task;
the ADAM configuration reproduces `flexarm reproduce`; bad files name the bad key;
gravity compensation; one and three flexible links per arm."""

from __future__ import annotations

import csv
import dataclasses
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexarm import FlexibleLinkSpec, InvalidInputError
from flexarm.adam.system import adam_system
from flexarm.contact import ContactParameters
from flexarm.control import run_experiment, write_csv
from flexarm.control.config.loader import load_config, parse_config
from flexarm.control.config.pair import config_plant, run_pair
from flexarm.control.outputs.run_files import run_columns

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((REPO / "examples").glob("*.toml"))
PANDA = REPO / "examples" / "panda_pair.toml"
ADAM = REPO / "examples" / "adam_pair.toml"
#: Examples whose task is reachable (panda_limits*.toml drive their joints to their
#: limits on purpose, where the QP law gives up task error: tests/test_qp_law.py).
TASK_EXAMPLES = [p for p in EXAMPLES if not p.stem.startswith("panda_limits")]


def test_examples_shipped():
    names = [p.name for p in EXAMPLES]
    assert "adam_pair.toml" in names
    assert any("pair" in n and "panda" in n for n in names)
    assert "ur5_pair.toml" in names


@pytest.fixture(scope="module")
def panda_run():
    return run_pair(PANDA)


@pytest.mark.parametrize("path", TASK_EXAMPLES, ids=lambda p: p.stem)
def test_example_integral_law_meets_task(path, panda_run):
    """Integral law: internal force within 5 % of the target over the last second, object
    within 5 mm of its motion over the whole run (positions from the sampled state)."""
    out = panda_run if path == PANDA else run_pair(path, law="integral")
    r, exp = out.result, out.pair.config.experiment
    target = exp.internal_wrench()
    last = r.t >= r.t[-1] - 1.0 - 1e-9
    force = r.h[last, 6:9]
    np.testing.assert_array_less(
        np.linalg.norm(force - target[:3], axis=1), 0.05 * np.linalg.norm(target[:3])
    )
    if target[3:].any():
        moment = r.h[last, 9:12]
        np.testing.assert_array_less(
            np.linalg.norm(moment - target[3:], axis=1), 0.05 * np.linalg.norm(target[3:])
        )
    # The desired path is rebuilt here from the configuration, not read from the result.
    p0 = r.z[0, :3]
    from pinocchio import exp3

    direction = exp3(r.z[0, 3:6]) @ np.asarray(exp.motion_direction)
    tau = np.clip(r.t / exp.motion_duration, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    desired = p0 + exp.motion_distance * s[:, None] * direction / np.linalg.norm(direction)
    err = np.linalg.norm(r.z[:, :3] - desired, axis=1)
    assert err[-1] < 5e-3 and err[last].max() < 5e-3
    if exp.velocity_feedforward:
        assert err.max() < 5e-3
    assert r.limit_violations.max() == 0


def test_adam_configuration_equals_reproduce(tmp_path):
    """run.csv of examples/adam_pair.toml is byte for byte reproduce's paper.csv."""
    run_pair(ADAM, tmp_path / "cfg")
    write_csv(run_experiment(adam_system(), "paper"), tmp_path / "paper.csv")
    assert (tmp_path / "cfg" / "run.csv").read_bytes() == (tmp_path / "paper.csv").read_bytes()
    assert (tmp_path / "cfg" / "run.png").stat().st_size > 0


def test_panda_run_writes_files(tmp_path, panda_run):
    """A written folder: the CSV has the generic columns and the URDFs are the used ones."""
    out = run_pair(PANDA, tmp_path, duration=0.05)
    for name in ("run.csv", "run.png", "arm1_flex.urdf", "arm2_flex.urdf", "playback.npz"):
        assert (tmp_path / name).is_file()
    with open(tmp_path / "run.csv") as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == run_columns(out.pair.system)
    assert (tmp_path / "arm1_flex.urdf").read_text() == out.pair.flexible_urdfs[0]


def test_grasp_closed_from_rough_guess(panda_run):
    pair = panda_run.pair
    assert pair.grasp.iterations > 0
    pos, rot = pair.system.grasp_error(pair.system.q0)
    assert pos < 1e-9 and rot < 1e-9


def _panda_data():
    return tomllib.loads(PANDA.read_text())


@pytest.mark.parametrize(
    ("where", "key", "expected"),
    [
        (lambda d: d, "colour", "colour"),
        (lambda d: d["arm"][1], "hnad", "arm[1].hnad"),
        (lambda d: d["task"], "K_zpp", "task.K_zpp"),
        (lambda d: d["object"], "density", "object.density"),
    ],
)
def test_unknown_key_named(where, key, expected):
    data = _panda_data()
    where(data)[key] = 1.0
    with pytest.raises(InvalidInputError) as err:
        parse_config(data, PANDA.parent)
    assert err.value.field == expected


@pytest.mark.parametrize(
    ("where", "key", "expected"),
    [
        (lambda d: d["arm"][0], "hand", "arm[0].hand"),
        (lambda d: d["task"], "K_hp", "task.K_hp"),
        (lambda d: d["object"], "mass", "object.mass"),
        (lambda d: d, "servo", "servo"),
        (lambda d: d["servo"], "K_sv", "servo.K_sv"),
    ],
)
def test_missing_value_named(where, key, expected):
    data = _panda_data()
    del where(data)[key]
    with pytest.raises(InvalidInputError) as err:
        parse_config(data, PANDA.parent)
    assert err.value.field == expected


def test_paths_relative_to_file(tmp_path):
    """A relative path resolves from the file, not from the working directory."""
    text = ADAM.read_text().replace("flexarm:urdf/", "../urdf/")
    beside = REPO / "examples" / "adam_pair.toml"
    cfg = parse_config(tomllib.loads(text), beside.parent, beside)
    assert cfg.arms[0].urdf == (REPO / "urdf" / "adam_arm.urdf").resolve()
    moved = tmp_path / "adam.toml"
    moved.write_text(text)
    with pytest.raises(InvalidInputError) as err:
        load_config(moved)
    assert err.value.field == "arm[0].urdf"


def test_flexarm_paths_travel(tmp_path):
    """``flexarm:`` names flexarm's own files: an example copied anywhere still loads."""
    moved = tmp_path / "elsewhere" / "adam.toml"
    moved.parent.mkdir()
    moved.write_text(ADAM.read_text())
    cfg = load_config(moved)
    assert cfg.arms[0].urdf.samefile(REPO / "urdf" / "adam_arm.urdf")
    assert cfg.arms[1].links == load_config(ADAM).arms[1].links
    bad = ADAM.read_text().replace("flexarm:urdf/adam_arm.urdf", "flexarm:urdf/nope.urdf", 1)
    with pytest.raises(InvalidInputError, match=re.escape("flexarm:urdf/adam_arm.urdf")) as err:
        parse_config(tomllib.loads(bad), tmp_path)
    assert err.value.field == "arm[0].urdf" and err.value.value == "flexarm:urdf/nope.urdf"


def test_grasp_section(tmp_path):
    """``[grasp]``: the compliant model and its contact parameters reach the run's plant."""
    data = tomllib.loads(ADAM.read_text())
    data["grasp"] = {"model": "compliant", "friction_coefficient": 0.5}
    cfg = parse_config(data, REPO / "examples")
    assert cfg.grasp == "compliant"
    assert cfg.contact == ContactParameters(friction_coefficient=0.5)
    assert parse_config(tomllib.loads(ADAM.read_text()), REPO / "examples").contact is None
    for grasp, field in (
        ({"model": "compliant", "friction_coefficient": -1.0}, "grasp.friction_coefficient"),
        ({"model": "rigid", "normal_stiffness": 1e4}, "grasp.normal_stiffness"),
        ({"model": "glued"}, "grasp.model"),
        ({"mu": 0.2}, "grasp.mu"),
    ):
        data["grasp"] = grasp
        with pytest.raises(InvalidInputError) as err:
            parse_config(data, REPO / "examples")
        assert err.value.field == field
    data.pop("grasp")
    data["object"]["grasp"] = "compliant"  # the grasp model in the wrong table
    with pytest.raises(InvalidInputError, match=r"\[grasp\]") as err:
        parse_config(data, REPO / "examples")
    assert err.value.field == "object.grasp"


def test_template_is_a_configuration_naming_every_key():
    """``flexarm run --template`` parses, and names every key the parser accepts."""
    from flexarm.cli.help_text import RUN_EPILOG
    from flexarm.control.config import loader as c
    from flexarm.control.config.qp_table import QP_KEYS
    from flexarm.control.config.template import config_template

    text = config_template()
    cfg = parse_config(tomllib.loads(text), REPO)
    assert cfg.grasp == "rigid" and cfg.layout == "paper"
    written = set(re.findall(r"^#? ?([A-Za-z_]+) =", text, flags=re.M))
    keys = {*c.TOP_KEYS, *c.ARM_KEYS, *c.OBJECT_KEYS, *c.TASK_KEYS, *c.SERVO_KEYS}
    keys |= {*c.GRASP_KEYS, *c.OUTPUT_KEYS, *QP_KEYS}
    keys -= {"arm", "object", "task", "servo", "grasp", "output", "qp"}  # the tables themselves
    assert keys - written - {"link"} == set()
    listed = set(re.findall(r"[A-Za-z_]+", RUN_EPILOG))
    assert keys - listed == set()


def test_name_titles_the_paper_layout(tmp_path, monkeypatch):
    """``name`` is the title of the paper layout's figure too (not the ADAM default)."""
    from flexarm.control.outputs import fig8 as plotting

    titles = []
    original = plotting.plot_fig8

    def spy(results, path=None, title=None):
        titles.append(title)
        return original(results, path, title=title)

    monkeypatch.setattr(plotting, "plot_fig8", spy)
    data = tomllib.loads(ADAM.read_text())
    data["name"] = "my own pair"
    data["task"]["duration"] = 0.03
    run_pair(parse_config(data, REPO / "examples"), tmp_path)
    assert titles == ["my own pair"]


def test_gravity_compensation_holds_pose():
    """Object held still under gravity: below 1 mm with compensation, centimetres without."""
    errors = {}
    for on in (True, False):
        out = run_pair(PANDA, motion_distance=0.0, duration=1.5, gravity_compensation=on)
        r = out.result
        # The target is the initial pose (the closed-chain equilibrium at q0).
        errors[on] = float(np.linalg.norm(r.z[-1, :3] - r.motion_target[-1]))
    assert errors[True] < 1e-3
    assert errors[False] > 5e-3


def _panda_links(n: int):
    specs = [
        FlexibleLinkSpec("panda_link2", 0.316, 1000.0, mass=0.6, axes=("x", "z")),
        FlexibleLinkSpec("panda_link4", 0.39, 1000.0, mass=2.0, axes=("x", "z")),
        FlexibleLinkSpec("panda_link6", 0.088, 30.0, mass=1.0, axes=("y", "z")),
    ]
    return tuple(specs[1:2] if n == 1 else specs)


@pytest.mark.parametrize("n_links", [1, 3])
def test_one_and_three_flexible_links_per_arm(tmp_path, n_links):
    cfg = load_config(PANDA)
    arms = tuple(dataclasses.replace(a, links=_panda_links(n_links)) for a in cfg.arms)
    cfg = dataclasses.replace(cfg, arms=arms)
    out = run_pair(cfg, tmp_path, duration=0.2)
    assert out.pair.system.fmodel.n_e == 2 * 2 * n_links
    with open(tmp_path / "run.csv") as fh:
        rows = list(csv.reader(fh))
    deltas = [c for c in rows[0] if c.startswith("delta_")]
    assert len(deltas) == 4 * n_links
    assert len(rows) == 1 + out.result.t.size
    np.testing.assert_allclose(
        np.array(rows[1:], float)[:, 13 : 13 + 4 * n_links], out.result.deflections, rtol=1e-15
    )


def test_run_cli(tmp_path, flexarm_command):
    cfg = tmp_path / "short_pair.toml"
    cfg.write_text(PANDA.read_text().replace("duration = 2.0", "duration = 0.05"))
    done = subprocess.run(
        [*flexarm_command, "run", str(cfg), "--out", str(tmp_path / "out"), "--quiet"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "run.csv").is_file()


def test_run_cli_names_bad_key(tmp_path, capsys):
    from flexarm.cli import main

    bad = tmp_path / "bad_pair.toml"
    bad.write_text(PANDA.read_text().replace("K_zp = ", "K_zq = "))
    assert main(["run", str(bad), "--out", str(tmp_path / "bad")]) == 2
    assert "task.K_zq" in capsys.readouterr().err


def test_help_lists_spec_keys_and_points_to_examples(capsys):
    """make-flexible --help names every FlexibleLinkSpec field; run --help an example file."""
    from flexarm.cli import main

    for argv in (["make-flexible", "--help"], ["run", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
    text = capsys.readouterr().out
    for f in dataclasses.fields(FlexibleLinkSpec):
        assert f"  {f.name} " in text
    assert "examples/panda_pair.toml" in text and (REPO / "examples" / "panda_pair.toml").is_file()


def test_compliant_grasp_from_a_configuration(tmp_path):
    """``[grasp] model = "compliant"`` on a generic pair: the run's CSV gets the contact
    columns; a pair with locked joints (the Panda's fingers) runs too, and its box slides
    out as Coulomb's law says."""
    from flexarm.control.scenario.compliant import COMPLIANT_COLUMNS

    ur5 = tomllib.loads((REPO / "examples" / "ur5_pair.toml").read_text())
    ur5["task"]["duration"] = 0.03
    ur5["grasp"] = {"model": "compliant", "friction_coefficient": 0.8}
    out = run_pair(parse_config(ur5, REPO / "examples"), tmp_path)
    assert config_plant(out.pair.config) == (
        "compliant",
        ContactParameters(friction_coefficient=0.8),
    )  # [grasp] chooses the plant; the system has no grasp flag
    assert hasattr(out.result, "contact") and not hasattr(out.pair.system, "grasp")
    with open(tmp_path / "run.csv") as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == run_columns(out.pair.system, out.result)
    assert tuple(header[-len(COMPLIANT_COLUMNS) :]) == COMPLIANT_COLUMNS
    assert out.summary.slip is not None
    panda = tomllib.loads(PANDA.read_text())
    panda["task"]["duration"] = 0.3
    panda["grasp"] = {"model": "compliant"}  # the paper's contact, mu = 0.2
    out = run_pair(parse_config(panda, REPO / "examples"))
    system, r = out.pair.system, out.result
    assert system.locked and not out.summary.held  # fingers locked; 2 mu F_n < m g: lost
    # Sliding under Coulomb friction from t = 0: slip = a t^2 / 2, a = g - 2 mu F_n / m.
    mu, m = ContactParameters().friction_coefficient, system.object.mass
    g = float(np.linalg.norm(system.model.gravity.linear))
    a = g - 2.0 * mu * min(r.column("F_n1")[0], r.column("F_n2")[0]) / m
    slip = np.maximum(r.column("slip_1"), r.column("slip_2"))
    early = (r.t > 0.02) & (slip < 0.8 * 0.5 * system.object.size[2])
    assert a > 0 and early.sum() >= 5
    np.testing.assert_allclose(slip[early], 0.5 * a * r.t[early] ** 2, rtol=0.1, atol=2e-4)
