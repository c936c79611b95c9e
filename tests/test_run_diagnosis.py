"""A run that fails is named by its cause (flexarm.control.scenario.run_diagnosis).

Issue 30: ``K_hp = 2.0`` (and a 1e12 N target) were answered "ProxSuite did not
solve the step's KKT system after 1390 iterations". The stable range the
message gives is checked against what is known independently: the paper's
law has a pole at :math:`z = -K_{hp}`, so its loop loses stability at
:math:`K_{hp} = 1` (docs/linear-models.md: 1.000; the integral law at 0.880),
to the bisection's width; a target is named when holding it needs more than
the joints' effort limits, computed here from the task Jacobian.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.run import run_experiment
from flexarm.exceptions import InvalidInputError

#: Relative width of the bisection of run_diagnosis, and the 3 decimals it prints.
TOL = 1e-3 + 5e-4


def _limit(message: str, field: str) -> float:
    m = re.search(rf"0 <= {field} < ([0-9.]+)", message)
    assert m, message
    return float(m.group(1))


@pytest.fixture(scope="module")
def adam():
    from flexarm.adam.system import adam_system

    return adam_system()


@pytest.mark.parametrize(("law", "limit"), [("paper", 1.0), ("integral", 0.880)])
def test_a_gain_outside_the_stable_range_is_named_with_the_range(adam, law, limit):
    with pytest.raises(InvalidInputError) as err:
        run_experiment(adam, law, Experiment(K_hp=2.0, duration=1.0))
    message = str(err.value)
    assert err.value.field == "K_hp" and err.value.value == 2.0
    assert "stable range" in message and "spectral radius" in message
    assert "the run failed: ProxSuite" in message  # the solver's words kept as the detail
    assert _limit(message, "K_hp") == pytest.approx(limit, rel=TOL, abs=1e-3)


def test_a_target_the_joints_cannot_exert_is_named(adam):
    from flexarm.control.scenario.linear_loop import experiment_controller
    from flexarm.control.scenario.servo import VelocityServo
    from flexarm.state import SystemState

    exp = Experiment(internal_force=1e12, duration=0.3)
    with pytest.raises(InvalidInputError) as err:
        run_experiment(adam, "paper", exp)
    assert err.value.field == "internal_force" and "the joints can exert" in str(err.value)
    # Independently: J^T h_d at the start against the URDF's effort limits.
    ctrl = experiment_controller(adam, VelocityServo.adam().gain, exp, "paper")
    J = ctrl.task_jacobian(SystemState(adam, adam.q0))
    h_d = np.zeros(12)
    h_d[6:] = exp.internal_wrench()
    tau = np.abs(J.T @ h_d)
    effort = np.asarray(adam.model.effortLimit)[adam.fmodel.theta_idx_v]
    assert np.max(tau / effort) > 1.0
    assert f"{np.max(tau):.4g} N m" in str(err.value)


def test_the_cli_says_it_in_one_line(tmp_path, capsys):
    cfg = tmp_path / "khp.toml"
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "examples" / "adam_pair.toml"
    cfg.write_text(
        src.read_text()
        .replace("K_hp = 0.4 ", "K_hp = 2.0 ", 1)
        .replace("duration = 6.0 ", "duration = 1.0 ", 1)
    )
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("flexarm: error: K_hp: got 2.0") and "stable range 0 <= K_hp < 1.0" in err


def test_a_stable_run_that_fails_otherwise_keeps_the_solvers_error(adam, monkeypatch):
    """No gain or target to blame: the original error stands (nothing invented)."""
    from flexarm.control.scenario import run as run_module
    from flexarm.exceptions import SolverError

    def fail(*args, **kwargs):
        raise SolverError("ProxSuite did not solve (injected)")

    monkeypatch.setattr(run_module, "_run_closed_chain", fail)
    with pytest.raises(SolverError, match="injected"):
        run_experiment(adam, "paper", Experiment(duration=0.3))
