"""The summary every command ends with (flexarm.control.outputs.summary), and the exit status.

Whether the compliant grasp holds is checked against the friction limit: the
box stays if the two patches' Coulomb force :math:`2\\mu F_n` (the normal force
the squeeze reached at ``t = 0``) exceeds its weight :math:`m g`, and falls
otherwise; the summary, the CSV's ``held`` column, the figure and the exit
status must all say the same.
"""

from __future__ import annotations

import csv
import dataclasses
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexarm.adam.params import PARAMS
from flexarm.adam.system import adam_system
from flexarm.contact import ContactParameters
from flexarm.control.outputs.fig8 import plot_fig8
from flexarm.control.outputs.summary import EXIT_ENDED_EARLY, format_summary, summarize
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.run import run_experiment

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
G = 9.81
SHORT = Experiment(duration=0.45)


def _weight_margin(result, mu, mass):
    """:math:`2\\mu F_n(0) - m g` [N], from the run's own normal-force columns."""
    f_n = min(result.column("F_n1")[0], result.column("F_n2")[0])
    return 2.0 * mu * f_n - mass * G


@pytest.fixture(scope="module")
def rigid():
    system = adam_system()
    return system, run_experiment(system, "paper", SHORT)


def test_rigid_run_reaches_its_duration(rigid):
    system, result = rigid
    s = summarize(system, result, SHORT)
    assert not s.ended_early and s.held and s.reason == ""
    assert s.reached == pytest.approx(SHORT.duration, abs=1e-12)
    # The window is the last second reached (here the whole run), mean of h[6:12].
    last = result.t >= result.t[-1] - 1.0
    np.testing.assert_allclose(s.wrench_reached, result.h[last, 6:12].mean(axis=0), rtol=0, atol=0)
    np.testing.assert_array_equal(s.wrench_target, SHORT.internal_wrench())
    assert set(s.peak_deflection) == {spec.link for spec in system.fmodel.links}
    text = format_summary(s)
    assert "ran to the end" in text and "[N]" in text and "[N m]" in text and "mm" in text


@pytest.mark.parametrize(
    ("mass", "force", "mu"),
    [(1.0, 20.0, 0.2), (0.5, 10.0, 1.0)],
    ids=["1 kg, 20 N, mu 0.2", "0.5 kg, 10 N, mu 1"],
)
def test_compliant_grasp_held_or_lost_as_friction_says(mass, force, mu):
    p = PARAMS.object_mass
    params = dataclasses.replace(PARAMS, object_mass=dataclasses.replace(p, value=mass))
    contact = ContactParameters(friction_coefficient=mu)
    system = adam_system(params)
    exp = dataclasses.replace(SHORT, internal_force=force)
    result = run_experiment(system, "paper", exp, plant="compliant", contact=contact)
    s = summarize(system, result, exp)
    margin = _weight_margin(result, mu, mass)
    # Far from the limit either way (the friction law's regularisation is 1e-3 m/s).
    assert abs(margin) > 0.5
    assert s.held == (margin > 0)
    assert s.ended_early == (not s.held)
    held = result.column("held")
    assert held[-1] == float(s.held) and np.all(held[:-1] == 1.0)
    text = format_summary(s)
    assert ("object LOST" in text) == (not s.held)
    fig = plot_fig8({"paper": result}, title="t")
    assert ("OBJECT LOST" in fig._suptitle.get_text()) == (not s.held)


def test_reproduce_answers_the_new_users_question(tmp_path, flexarm_command):
    """One line: will 20 N hold a 1 kg box in the ADAM pair with the compliant grasp?"""
    proc = subprocess.run(
        [
            *flexarm_command,
            "reproduce",
            "--grasp",
            "compliant",
            "--object-mass",
            "1.0",
            "--internal-force",
            "20",
            "--quiet",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    # 2 mu F_n < m g for both laws (mu = 0.2, F_n <= 20 N): the box falls.
    assert proc.returncode == EXIT_ENDED_EARLY, proc.stderr
    assert proc.stdout.count("object LOST") == 2, proc.stdout
    assert "wrote" in proc.stdout  # --quiet removes only the progress bar
    for law in ("paper", "integral"):
        with open(tmp_path / f"{law}.csv", newline="") as fh:
            rows = list(csv.reader(fh))
        assert rows[0][-1] == "held" and float(rows[-1][-1]) == 0.0


def test_quiet_run_prints_its_summary(tmp_path, flexarm_command):
    proc = subprocess.run(
        [
            *flexarm_command,
            "run",
            "flexarm:examples/adam_pair.toml",
            "--out",
            str(tmp_path),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "paper law: 6.000 s of 6.000 s simulated, ran to the end" in proc.stdout
    assert "wrote" in proc.stdout


@pytest.fixture(scope="module")
def limit_runs():
    """The limit scenario under the pseudo-inverse law and the QP law."""
    from flexarm.control.config.pair import build_pair, config_controller

    pair = build_pair(EXAMPLES / "panda_limits.toml")
    cfg = pair.config
    runs = {
        name: run_experiment(
            pair.system, cfg.law, cfg.experiment, servo=pair.servo, controller=controller
        )
        for name, controller in (("pinv", None), ("qp", config_controller(cfg)))
    }
    return pair, runs


def test_the_summary_reports_what_the_limits_and_the_qp_cost(limit_runs):
    from flexarm.control.laws.interface import JointLimits, limit_excursions

    pair, runs = limit_runs
    limits = JointLimits.from_system(pair.system)
    for name, result in runs.items():
        s = summarize(pair.system, result, pair.config.experiment)
        ex = limit_excursions(limits, result.theta, result.theta_dot)
        n_pos, (d_pos, j_pos), n_vel, (d_vel, j_vel) = s.excursions
        assert (n_pos, n_vel) == (ex.position_count.sum(), ex.velocity_count.sum())
        assert d_pos == ex.position_depth.max() and d_vel == ex.velocity_depth.max()
        assert s.force_range == (result.h[:, 6].min(), result.h[:, 6].max())
        text = format_summary(s)
        assert "F_rx over the run" in text
        if name == "pinv":
            assert n_pos > 0 and n_vel > 0 and s.qp is None
            assert j_pos in text and j_vel in text and "joint limits left" in text
        else:
            assert n_pos == n_vel == 0 and "none violated" in text
            log = result.law_log
            assert s.qp == (
                np.count_nonzero(log["active_bounds"]),
                result.t.size,
                log["task_rate_error"].max(),
            )
            assert f"{s.qp[0]} of {s.qp[1]} samples" in text
