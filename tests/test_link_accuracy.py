"""``flexarm validate``: the table's checks, its printed columns, the verdict, files and command.

The printed tables are read back (:func:`~flexarm.control.link_accuracy.table.read_table`)
and each cell compared with the row it shows, so a column holds what its heading
says; the verdict is recomputed from the rows. The ADAM arm named by its URDF and
spec gives the default's rows (two code paths to one arm), and the shipped UR5 spec
ends with a verdict naming a lumped model within 2 % of ``precise``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.control.link_accuracy.report import (
    ValidationRow,
    arm_rows,
    experiment_rows,
    single_link_rows,
    validate,
    write_validation,
)
from flexarm.control.link_accuracy.table import read_table
from flexarm.control.scenario.run import Experiment

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def arm():
    return arm_rows()


def _value(rows, case, quantity, model):
    (r,) = [r for r in rows if (r.case, r.quantity, r.model) == (case, quantity, model)]
    return r.value


def _err(rows, case, quantity, model):
    (r,) = [r for r in rows if (r.case, r.quantity, r.model) == (case, quantity, model)]
    return r.error


def test_beam_models_beat_paper_on_the_arms_first_frequency(arm):
    """Against precise (N = 20), joints locked, modes paired by character.

    Straight, every beam model; at the experiment's posture, whose first mode is a
    torsion-bending one, the models with a twist coordinate; and there the in-plane
    mode (f2) for all of them.
    """
    paper = abs(_err(arm, "straight", "f1", "paper"))
    for model in ("beam", "beam2", "beam+torsion", "beam2+torsion"):
        assert abs(_err(arm, "straight", "f1", model)) < paper, model
    paper = abs(_err(arm, "posture", "f1", "paper"))
    for model in ("beam+torsion", "beam2+torsion"):
        assert abs(_err(arm, "posture", "f1", model)) < paper, model
    paper = abs(_err(arm, "posture", "f2", "paper"))
    for model in ("beam", "beam2", "beam+torsion", "beam2+torsion"):
        assert abs(_err(arm, "posture", "f2", model)) < paper, model


def test_modes_are_paired_by_character(arm):
    """Without a twist coordinate the torsion-bending mode has no partner of its kind."""
    for model in ("paper", "beam", "beam2"):
        assert _value(arm, "posture", "f1 link3 twist", model) == 0.0
        assert _value(arm, "posture", "f1 overlap", model) < 0.5
    for model in ("beam+torsion", "beam2+torsion", "precise10"):
        assert _value(arm, "posture", "f1 overlap", model) > 0.9
    for r in arm:
        if r.quantity.endswith("overlap"):
            assert 0.0 <= r.value <= 1.0 + 1e-12


def test_precise_arm_frequencies_converge(arm):
    for case in ("straight", "posture"):
        for k in range(1, 5):
            e5, e10 = (abs(_err(arm, case, f"f{k}", f"precise{n}")) for n in (5, 10))
            assert e10 < e5
            assert _err(arm, case, f"f{k}", "precise20") == 0.0


def test_table_has_every_error_and_its_files(tmp_path, arm):
    links = single_link_rows(models=(("paper", 10), ("precise", 10)))
    exp = experiment_rows(
        models=(("paper", 10), ("beam", 10)), experiment=Experiment(duration=0.15)
    )
    rows = links + arm + exp
    assert all(isinstance(r, ValidationRow) for r in rows)
    # Every error is value / reference - 1, as stored; a cost has none.
    for r in rows:
        if r.quantity == "cost per step":
            assert math.isnan(r.error) and r.reference == _value(
                exp, "paper law", r.quantity, "paper"
            )
        elif r.reference != 0.0:
            assert r.error == pytest.approx(
                r.value / r.reference - 1.0, rel=1e-12, abs=1e-15, nan_ok=True
            )
    csv_path, png_path = write_validation(rows, tmp_path)
    with open(csv_path) as fh:
        back = list(csv.DictReader(fh))
    assert len(back) == len(rows)
    assert {b["section"] for b in back} == {"link", "arm", "experiment"}
    np.testing.assert_allclose([float(b["error"]) for b in back], [r.error for r in rows])
    assert png_path.stat().st_size > 10_000
    quantities = {r.quantity for r in exp}
    assert {"F_rx last 1 s", "cost per step"} <= quantities
    assert sum(q.startswith("peak") for q in quantities) == 8


def test_models_without_a_twist_coordinate_have_no_twist():
    rows = single_link_rows(models=(("paper", 10), ("beam", 10), ("beam", 10, True)))
    for r in rows:
        if r.quantity in ("tip_twist", "torsion_frequency") and r.model != "beam+torsion":
            assert math.isnan(r.value) and math.isnan(r.error), r
    twist = [r for r in rows if r.quantity == "tip_twist" and r.model == "beam+torsion"]
    assert all(abs(r.error) < 1e-9 for r in twist)  # GJ/l exactly, a static solve


def test_cli_help_lists_validate(flexarm_command):
    out = subprocess.run([*flexarm_command, "validate", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "--quick" in out.stdout and "precise" in out.stdout


def test_validation_figure(figure_checks):
    """Exact zeros draw no bar, the 1 % line is in the legend, legends cover no bar."""
    from flexarm.control.link_accuracy.report import plot_validation

    def row(section, case, quantity, model, error):
        return ValidationRow(section, case, quantity, model, 1.0 + error, 1.0, error, "-")

    rows = [
        row("link", "link3", "f1", "paper", -0.23),
        row("link", "link3", "f1", "precise20", 0.0),  # exact
        row("link", "link3", "twist", "paper", float("nan")),  # no torsion
        row("link", "link3", "twist", "precise20", 0.0),
        row("arm", "straight", "f1", "paper", 0.3),
        row("arm", "straight", "f1", "precise20", 0.0),
        row("experiment", "paper law", "cost per step", "paper", 0.0),
        row("experiment", "paper law", "cost per step", "precise20", 25.0),
    ]
    fig = plot_validation(rows)
    drawn = [p.get_height() for ax in fig.axes for p in ax.patches]
    np.testing.assert_array_equal(sorted(drawn), [0.23, 0.3, 25.0])  # no bar for 0, nan
    zeros = [t for ax in fig.axes for t in ax.texts if t.get_text() == "0"]
    assert len(zeros) == 4
    assert "1 %" in figure_checks.legend_labels(fig)
    assert figure_checks.legend_overlaps(fig) == []
    assert figure_checks.unlabelled(fig) == []
    assert all("− 1|" in ax.get_ylabel() and "ratio for" not in ax.get_ylabel() for ax in fig.axes)


# ------------------------------------------------------------------ the printed report
def _run_validate(**kwargs):
    """``validate`` with its stdout and stderr: ``(rows, out, err)``."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rows = validate(**kwargs)
    return rows, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def adam_report(tmp_path_factory):
    return _run_validate(out_dir=tmp_path_factory.mktemp("validate"))


def _tables(text: str) -> list[str]:
    """Each printed table, from its ``  model`` heading to its last row."""
    lines = text.splitlines()
    starts = [i for i, line in enumerate(lines) if line.startswith("  model ")]
    out = []
    for i in starts:
        j = i + 1
        while j < len(lines) and lines[j].startswith("  ") and lines[j].strip():
            j += 1
        out.append("\n".join(lines[i:j]))
    return out


def test_printed_columns_mean_their_headings(adam_report):
    rows, out, _ = adam_report
    tables = _tables(out)
    link3, link5, straight, posture, cost, verdict = tables
    get = {(r.section, r.case, r.quantity, r.model): r for r in rows}
    headings = {"f1 error %": "frequency", "tip defl. error %": "tip_deflection",
                "sag error %": "sag", "twist error %": "tip_twist",
                "f_twist error %": "torsion_frequency"}  # fmt: skip
    for case, table in (("link3", link3), ("link5", link5)):
        for model, cells in read_table(table).items():
            for heading, quantity in headings.items():
                r = get["link", case, quantity, model]
                if math.isnan(r.error):
                    assert math.isnan(cells[heading]), (case, model, heading)
                else:  # printed to 3 decimals of a per cent
                    assert cells[heading] == pytest.approx(100 * r.error, abs=5e-4)
    for case, table in (("straight", straight), ("posture", posture)):
        for model, cells in read_table(table).items():
            for k in range(1, 5):
                r = get["arm", case, f"f{k}", model]
                assert cells[f"f{k} error %"] == pytest.approx(100 * r.error, abs=5e-4)
            least = min(get["arm", case, f"f{k} overlap", model].value for k in range(1, 5))
            assert cells["least overlap"] == pytest.approx(least, abs=5e-4)
    for model, cells in read_table(cost).items():
        assert cells["nv"] == get["cost", "ADAM arm", "nv", model].value
        fd = get["cost", "ADAM arm", "forward dynamics", model].value
        assert cells["fwd dyn. [us]"] == pytest.approx(1e6 * fd, abs=5e-3)
    assert "worst |f error| %" in verdict.splitlines()[0]


def test_no_cost_is_printed_as_an_error(adam_report):
    rows, out, _ = adam_report
    costs = [r for r in rows if r.section == "cost"]
    assert costs and all(math.isnan(r.error) for r in costs)
    paper_nv = next(r.value for r in costs if r.model == "paper" and r.quantity == "nv")
    assert all(r.reference == paper_nv for r in costs if r.quantity == "nv")
    from flexarm.adam.arm import adam_arm_model

    assert paper_nv == adam_arm_model().model.nv
    for table in _tables(out)[:4]:  # the error tables have no cost column
        assert "nv" not in table.splitlines()[0].split() and "[us]" not in table


def test_verdict_is_the_smallest_model_within_2_percent(adam_report):
    rows, out, _ = adam_report
    freq = [r for r in rows if r.section == "arm" and r.quantity[1:].isdigit()]
    overlap = {(r.case, r.quantity.split()[0], r.model): r.value
               for r in rows if r.quantity.endswith("overlap")}  # fmt: skip
    nv = {r.model: r.value for r in rows if r.section == "cost" and r.quantity == "nv"}
    ok = [
        m for m in nv if m != "precise20"
        and all(abs(r.error) <= 0.02 and overlap[r.case, r.quantity, m] >= 0.9
                for r in freq if r.model == m)
    ]  # fmt: skip
    chosen = min(ok, key=lambda m: nv[m])
    last = out.strip().splitlines()
    use = next(line for line in last if line.startswith("use "))
    assert use.startswith(f"use {chosen} for ADAM arm:")
    assert f"cost nv {nv[chosen]:.0f} against {nv['precise20']:.0f} for precise20" in use
    lines = _tables(out)[-1].splitlines()
    cells = [re.split(r"\s{2,}", line.strip()) for line in lines]
    assert cells[0] == ["model", "nv", "worst |f error| %", "least overlap", "at", "verdict"]
    for model, n, worst, least, *_ in cells[1:]:
        mine = [r for r in freq if r.model == model]
        assert float(n) == nv[model]
        if model != "precise20":
            assert float(worst) == pytest.approx(100 * max(abs(r.error) for r in mine), abs=5e-4)
        least_ref = min(overlap[r.case, r.quantity, model] for r in mine)
        assert float(least) == pytest.approx(least_ref, abs=5e-4)
    assert {c[0] for c in cells[1:]} == set(nv)
    assert [c[0] for c in cells[1:] if c[-1].endswith("<- use")] == [chosen]


def test_progress_is_printed_as_each_step_runs(adam_report):
    _, _, err = adam_report
    steps = [line for line in err.splitlines() if line.startswith("[")]
    assert [s.split("]")[0] for s in steps] == ["[1/3", "[1/3", "[2/3", "[2/3", "[3/3", "[3/3"]
    assert steps[0].endswith("...") and steps[1].endswith(" s")


def test_ur5_spec_ends_with_a_lumped_model_within_2_percent(tmp_path, capsys):
    args = ["example-robot-data:ur_description/urdf/ur5_robot.urdf", "--spec",
            "flexarm:urdf/ur5_spec.toml", "--out", str(tmp_path)]  # fmt: skip
    assert main(["validate", *args]) == 0
    out = capsys.readouterr().out
    use = next(line for line in out.splitlines() if line.startswith("use "))
    chosen = use.split()[1]
    assert not chosen.startswith("precise"), use  # a lumped model
    with open(tmp_path / "validate.csv") as fh:
        rows = list(csv.DictReader(fh))
    errors = [float(r["error"]) for r in rows
              if r["model"] == chosen and r["section"] == "arm" and r["quantity"][1:].isdigit()]  # fmt: skip
    assert len(errors) == 4 and max(abs(e) for e in errors) <= 0.02


def test_adam_by_urdf_and_spec_gives_the_defaults_rows():
    """The default arm (from ADAM's parameters) and its URDF and spec: the same modes."""
    from flexarm.adam.params import PARAMS
    from flexarm.control.link_accuracy.subject import validated_arms
    from flexarm.one_arm import OneArm
    from flexarm.spec import load_specs

    posture = dict(zip(PARAMS.value("joint_names"), PARAMS.value("posture_arm1"), strict=True))
    arm = OneArm(REPO / "urdf" / "adam_arm.urdf",
                 tuple(load_specs(REPO / "urdf" / "adam_arm_spec.toml")), posture)  # fmt: skip
    (named,) = validated_arms(arm)
    models = (("paper", 10), ("beam2", 10, True), ("precise", 20))
    got = {(r.quantity, r.model): r for r in arm_rows(named, models)}
    ref = {(r.quantity, r.model): r for r in arm_rows(models=models) if r.case == "posture"}
    assert got.keys() == ref.keys()
    for key, r in ref.items():
        assert got[key].value == pytest.approx(r.value, rel=1e-9, abs=1e-12), key


def test_a_spec_without_rods_names_what_it_cannot_build(tmp_path):
    from flexarm.control.config.arms import pair_arms, resolve_arms

    arms = pair_arms(resolve_arms(str(REPO / "examples" / "panda_pair.toml")))
    rows, out, _ = _run_validate(out_dir=tmp_path, arm=arms)
    assert {r.model for r in rows} == {"paper"}
    assert "not built: precise5, precise10, precise20: link 'panda_link2': diameter" in out
    assert "no verdict: precise20 cannot be built for arms 1 and 2 of panda_pair.toml" in out


def test_the_experiment_is_adams(tmp_path, capsys):
    args = ["validate", "flexarm:examples/ur5_pair.toml", "--quick", "--out", str(tmp_path)]
    assert main(args) == 2
    assert "flexarm: error: --experiment" in capsys.readouterr().err
    from flexarm.exceptions import InvalidInputError
    from flexarm.one_arm import OneArm
    from flexarm.spec import load_specs

    arm = OneArm(
        REPO / "urdf" / "adam_arm.urdf", tuple(load_specs(REPO / "urdf" / "adam_arm_spec.toml"))
    )
    with pytest.raises(InvalidInputError, match="--experiment"):
        validate(tmp_path, sections=("experiment",), arm=arm, progress=False)


def test_each_model_keeps_its_colour_in_every_panel(adam_report, tmp_path):
    from flexarm.control.link_accuracy.plot import model_colours, plot_validation

    rows = adam_report[0]
    fig = plot_validation(rows)
    colours = model_colours(r.model for r in rows)
    assert len(set(colours.values())) == len(colours)  # no two models share one
    for ax in fig.axes:
        legend = ax.get_legend()
        for handle, text in zip(legend.legend_handles, legend.get_texts(), strict=True):
            if text.get_text() in colours:
                assert tuple(handle.get_facecolor()) == pytest.approx(colours[text.get_text()])
    arm_axis = fig.axes[1]
    labels = [t.get_text() for t in arm_axis.get_xticklabels()]
    assert len(labels) == 8 and all(label.split("\n")[1][0] == "f" for label in labels)
