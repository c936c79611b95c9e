"""Every run's cost estimated and checked before it starts (flexarm.control.scenario.run_cost).

Issue 30: ``duration = 1e5`` was accepted as a 28-hour run with no estimate.
The estimate is the physics steps, :math:`(t_{rest} + t_{pre} + t_{run})/\\Delta t`,
computed here independently from the experiment's fields; a run above the
limit is refused before anything is built, the limit is raised by
``--max-steps`` / ``max_steps=``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import pytest

from flexarm.cli import main
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.run import run_experiment
from flexarm.control.scenario.run_cost import DEFAULT_MAX_STEPS, check_run_cost, run_cost
from flexarm.exceptions import InvalidInputError

ADAM_PAIR = Path(__file__).resolve().parents[1] / "examples" / "adam_pair.toml"


def test_the_estimate_is_simulated_time_over_the_step():
    exp = Experiment(duration=2.0, rest_time=0.5, physics_step=5e-4, control_period=0.015)
    cost = run_cost(exp, pre_roll=1.0)
    assert cost.simulated == 2.0 + 0.5 + 1.0
    assert cost.steps == pytest.approx(3.5 / 5e-4, rel=1e-12)
    no_rest = dataclasses.replace(exp, rest_start=False)
    assert run_cost(no_rest).steps == pytest.approx(2.0 / 5e-4, rel=1e-12)


def test_a_day_long_run_is_refused_at_once_with_its_estimate(bounded):
    exp = Experiment(duration=1e5)
    with pytest.raises(InvalidInputError) as err:
        bounded(lambda: run_experiment(experiment=exp))  # before the pair is even built
    message = str(err.value)
    steps = (exp.rest_time + exp.duration) / exp.physics_step
    assert err.value.field == "duration" and f"{steps:.4g} steps" in message
    assert "--max-steps" in message and " h on the Python path" in message


def test_the_limit_is_a_flag_and_an_argument():
    exp = Experiment(duration=0.3)
    steps = run_cost(exp).steps
    with pytest.raises(InvalidInputError, match="at most 100 physics steps"):
        check_run_cost(exp, max_steps=100)
    assert check_run_cost(exp, max_steps=steps).steps == steps  # the limit itself is allowed
    assert check_run_cost(exp).steps <= DEFAULT_MAX_STEPS
    with pytest.raises(InvalidInputError) as err:
        check_run_cost(exp, max_steps=0)
    assert err.value.field == "max_steps"


@pytest.mark.parametrize("command", [["reproduce"], ["run", str(ADAM_PAIR)]])
def test_the_cli_refuses_a_run_above_max_steps(tmp_path, capsys, command):
    """``--max-steps 100`` makes the 6 s experiment too long: refused before it starts."""
    start = time.perf_counter()
    assert main([*command, "--max-steps", "100", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "duration" in err and "at most 100 physics steps" in err and "--max-steps" in err
    assert "Traceback" not in err
    assert time.perf_counter() - start < 60.0
    assert not any(tmp_path.iterdir())  # nothing written: it never started


def test_a_configuration_names_task_duration(tmp_path, capsys):
    cfg = tmp_path / "long.toml"
    cfg.write_text(ADAM_PAIR.read_text().replace("duration = 6.0 ", "duration = 1e5 ", 1))
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "flexarm: error: task.duration" in capsys.readouterr().err
