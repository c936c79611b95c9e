"""The section-6 experiment with the compliant grasp (flexarm.control.scenario.compliant).

Independent references: the rigid KKT weld run on the same schedule (the rigid
limit), Coulomb's law for the holding squeeze :math:`N^* = m g / (2\\mu)`
computed here from the object's mass, gravity and μ, and
:func:`flexarm.control.run_experiment` (the welded schedule's rigid path).
"""

from __future__ import annotations

import csv
import dataclasses

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from flexarm.cli import main
from flexarm.contact import CompliantSystem, ContactParameters
from flexarm.control import CSV_COLUMNS, ControlLaw, Experiment, run_experiment
from flexarm.control.outputs.fig8 import FIG8_PANELS, SLIP_PANELS, plot_fig8
from flexarm.control.scenario.compliant import COMPLIANT_COLUMNS, CompliantGrasp

MU = ContactParameters().friction_coefficient


def holding_squeeze(system) -> float:
    """:math:`N^* = m g / (2\\mu)`: two faces, the weight tangential to both (ADAM)."""
    g = float(np.linalg.norm(system.model.gravity.linear))
    return system.object.mass * g / (2.0 * MU)


@pytest.fixture(scope="module")
def coulomb_runs(adam):
    """The 6 s scenario (integral law) at +20 % and -20 % of the holding squeeze."""
    cs = CompliantSystem(adam)
    n_star = holding_squeeze(adam)
    out = {}
    for factor in (1.2, 0.8):
        exp = dataclasses.replace(Experiment(), internal_force=factor * n_star)
        out[factor] = run_experiment(adam, "integral", exp, plant=CompliantGrasp(cs))
    return out


def test_above_the_coulomb_threshold_the_box_holds_without_creep(coulomb_runs):
    r = coulomb_runs[1.2]
    assert r.t[-1] == pytest.approx(Experiment().duration)  # the run went to the end
    slip = np.maximum(r.column("slip_1"), r.column("slip_2"))
    assert slip.max() < 1e-3
    assert np.all(r.column("stick_1") == 1.0) and np.all(r.column("stick_2") == 1.0)
    hold = r.t >= Experiment().motion_duration + 0.5  # no creep while holding still
    assert np.ptp(slip[hold]) < 1e-6
    np.testing.assert_allclose(r.column("F_n1")[hold], r.references[hold, 1], rtol=0.02)


def test_below_the_coulomb_threshold_the_box_slides_out(coulomb_runs, adam):
    r = coulomb_runs[0.8]
    slip = np.maximum(r.column("slip_1"), r.column("slip_2"))
    assert r.t[-1] < 1.0  # lost long before the end of the run
    assert np.all(np.diff(slip) > 0.0)  # it slides at once and never stops
    half_height = 0.5 * adam.object.size[2]
    assert slip[-1] > half_height  # off the face
    assert np.all(r.column("stick_1")[1:] == 0.0)
    # Sliding under Coulomb friction: a = g - 2 mu N / m, so slip = a t^2 / 2.
    n = r.references[0, 1]
    g = float(np.linalg.norm(adam.model.gravity.linear))
    a = g - 2 * MU * n / adam.object.mass
    early = (r.t > 0.02) & (slip < 0.8 * half_height)
    np.testing.assert_allclose(slip[early], 0.5 * a * r.t[early] ** 2, rtol=0.1, atol=2e-4)


def test_stiff_sticky_contacts_approach_the_rigid_grasp(adam):
    """k = 1e6 N/m, mu = 5: F_rx and y_a within 2 %, the box's pose within 0.5 mm."""
    exp = dataclasses.replace(
        Experiment(), duration=1.0, motion_duration=0.8, motion_distance=0.05, physics_step=2.5e-4
    )
    params = ContactParameters(normal_stiffness=1e6, normal_damping=100.0, friction_coefficient=5.0)
    cs = CompliantSystem(adam, params)
    soft = run_experiment(adam, "integral", exp, plant=CompliantGrasp(cs, pre_roll=0.3))
    weld = run_experiment(adam, "integral", exp, plant=CompliantGrasp(pre_roll=0.3, welded=True))
    F_rx = weld.column("F_rx")
    np.testing.assert_allclose(soft.column("F_rx"), F_rx, atol=0.02 * np.abs(F_rx).max())
    travel = weld.column("y_a") - weld.column("y_a")[0]
    np.testing.assert_allclose(
        soft.column("y_a") - soft.column("y_a")[0], travel, atol=0.02 * np.abs(travel).max()
    )
    assert np.abs(travel).max() > 0.9 * exp.motion_distance  # it did move
    dist = np.linalg.norm(soft.object_position - weld.object_position, axis=1)
    assert dist.max() < 5e-4


def test_the_glue_reproduces_run_experiment_on_the_rigid_plant(adam):
    exp = dataclasses.replace(Experiment(), duration=0.3)
    # The compliant plant runs the Python path; compare with the rigid Python path, bit for bit.
    ref = run_experiment(adam, "paper", exp, kernel="python")
    glue = run_experiment(adam, "paper", exp, plant=CompliantGrasp(pre_roll=0.0, welded=True))
    np.testing.assert_array_equal(glue.base.report, ref.report)


def test_compliant_fig8_adds_the_slip_row(coulomb_runs, figure_checks):
    fig = plot_fig8({"+20 %": coulomb_runs[1.2], "-20 %": coulomb_runs[0.8]})
    # The -20 % run loses the box: a last row (m) with its height, its right panel hidden.
    assert len(fig.axes) == len(FIG8_PANELS) + len(SLIP_PANELS) + 2
    assert fig.axes[-2].get_ylabel().startswith("(m) box height")
    assert not fig.axes[-1].get_visible()
    slip_axes = fig.axes[len(FIG8_PANELS) : len(FIG8_PANELS) + len(SLIP_PANELS)]
    assert slip_axes[0].get_ylabel() == SLIP_PANELS[0][1]
    slip_line = slip_axes[0].lines[0].get_ydata()
    np.testing.assert_array_equal(slip_line, 1e3 * coulomb_runs[1.2].column("slip_1"))  # mm
    # The slip row keeps each run's colour and style; hand 2 has markers; both hands of
    # both runs are drawn and named in the (one) legend, which covers no data.
    for ax in slip_axes:
        runs = [ln for ln in ax.get_lines() if not ln.get_label().startswith("object lost")]
        assert len(runs) == 4
        styles = [(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in runs]
        assert len(set(styles)) == 4
        main = {(ln.get_color(), ln.get_linestyle()) for ln in fig.axes[0].get_lines()[:2]}
        assert {(c, s) for c, s, _ in styles} == main
    labels = figure_checks.legend_labels(fig)
    assert {"+20 %", "-20 %", "+20 %, hand 2 (markers)", "-20 %, hand 2 (markers)"} <= set(labels)
    assert figure_checks.legend_overlaps(fig) == []
    assert figure_checks.unlabelled(fig) == []


def test_reproduce_compliant_writes_the_extra_columns(tmp_path):
    out = tmp_path / "compliant"
    # The paper's 10 N (or 29 % of it) cannot hold 0.5 kg at mu 0.2: the box is lost and
    # the command says so in its exit status (3: a run ended early).
    assert main(["reproduce", "--grasp", "compliant", "--quiet", "--out", str(out)]) == 3
    for law in ("paper", "integral"):
        with open(out / f"{law}.csv") as fh:
            rows = list(csv.reader(fh))
        assert tuple(rows[0]) == CSV_COLUMNS + COMPLIANT_COLUMNS
        slip = np.array([float(r[rows[0].index("slip_1")]) for r in rows[1:]])
        assert slip[-1] > 0.04
        held = [float(r[rows[0].index("held")]) for r in rows[1:]]
        assert held[-1] == 0.0 and set(held[:-1]) == {1.0}
    assert (out / "fig8.png").stat().st_size > 0


def test_cli_refuses_the_compliant_grasp_on_the_linear_plant(tmp_path, capsys):
    """``--grasp compliant`` chooses the plant; with ``--plant linear`` it names the reason."""
    argv = ["reproduce", "--plant", "linear", "--grasp", "compliant", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "plant" in err and "no linearisation" in err
    assert not (tmp_path / "paper.csv").exists()


def test_cli_refuses_contact_options_on_a_rigid_grasp(tmp_path, capsys):
    assert main(["reproduce", "--mu", "0.3", "--out", str(tmp_path)]) == 2
    assert "--grasp" in capsys.readouterr().err


def test_the_cooperative_system_does_not_import_the_contact_model():
    """The grasp model left the system: flexarm.cooperative no longer reaches up to flexarm.contact."""
    from .test_layering import GRAPH

    assert "flexarm.cooperative" in GRAPH["flexarm.contact.system"]  # (the graph sees imports)
    assert sorted(d for d in GRAPH["flexarm.cooperative"] if d.startswith("flexarm.contact")) == []


def test_a_compliant_grasp_refuses_the_linear_plant():
    """The grasp is chosen with the plant: the system has no flag; the linear plant refuses it."""
    from flexarm import InvalidInputError
    from flexarm.adam.system import adam_system
    from flexarm.control.scenario.run import plant_choice

    system = adam_system()
    assert not hasattr(system, "grasp") and not hasattr(system, "contact")
    grasp = plant_choice("compliant")  # what plant="compliant" runs on: the paper's contact
    assert grasp.compliant_system(system).params == ContactParameters()
    with pytest.raises(InvalidInputError) as info:
        run_experiment(system, "paper", plant="linear", contact=ContactParameters())
    assert info.value.field == "plant"
    assert "sticks or slides" in str(info.value)


# ------------------------------------------------------------- any law on the grasp
class WrappedLaw(ControlLaw):
    """A user's law: the built-in hybrid law behind the interface (its output validated)."""

    def __init__(self, inner):
        self.inner = inner
        self.control_period = inner.control_period
        self.needs_state = inner.needs_state
        self.uses_sample_torque = inner.uses_sample_torque

    def reset(self):
        self.inner.reset()

    def sample_torque(self, state):
        return self.inner.sample_torque(state)

    def command(self, sample):
        return self.inner.command(sample)


#: A box held at mu = 1 (2 mu F_n = 5.7 N > m g = 4.9 N even at the paper law's 2.86 N).
HELD = CompliantGrasp(ContactParameters(friction_coefficient=1.0), pre_roll=0.2)
SHORT = dataclasses.replace(Experiment(), duration=0.4, motion_duration=0.3)


@pytest.fixture(scope="module")
def held_run(adam):
    return run_experiment(adam, "paper", SHORT, plant=HELD)


@pytest.mark.parametrize("wrap", [False, True], ids=["builtin object", "user subclass"])
def test_the_builtin_law_as_controller_is_the_builtin_run_bit_for_bit(adam, held_run, wrap):
    """One loop: the law object the built-in path makes, passed as ``controller=`` (or behind
    a user's ControlLaw), runs the same operations on the same inputs."""
    from flexarm.control import VelocityServo

    law = SHORT.controller(adam, VelocityServo.adam().gain, "paper")
    res = run_experiment(
        adam, "paper", SHORT, plant=HELD, controller=WrappedLaw(law) if wrap else law
    )
    assert res.law == ("WrappedLaw" if wrap else "SymmetricHybridController")
    assert np.all(res.column("held") == 1.0)
    for field in ("report", "h", "z", "command", "configurations"):
        np.testing.assert_array_equal(getattr(res.base, field), getattr(held_run.base, field))
    np.testing.assert_array_equal(res.contact, held_run.contact)


@pytest.mark.parametrize("share", [0.0, 0.5], ids=["velocity", "half as torque"])
def test_a_law_written_on_the_interface_runs_on_the_compliant_grasp(adam, held_run, share):
    """Eq. (29) re-derived (NumPy's pinv; part of the force rate sent as the torque
    Lambda d it stands for) reproduces the built-in law on the compliant grasp."""
    from flexarm.control import VelocityServo

    from .test_law import PaperLaw

    law = PaperLaw(SHORT, VelocityServo.adam().gain, feedforward_share=share)
    res = run_experiment(adam, "paper", SHORT, plant=HELD, controller=law)
    ref = held_run.base
    # As on the rigid plant (tests/test_law.py): two formulations' rounding, amplified by
    # the closed loop over its samples; the force scale is the 10 N target.
    np.testing.assert_allclose(res.base.h, ref.h, rtol=0, atol=1e-9 * 10.0)
    np.testing.assert_allclose(res.base.z, ref.z, rtol=0, atol=1e-12)
    contact = held_run.contact
    np.testing.assert_allclose(res.contact[:, :2], contact[:, :2], rtol=0, atol=1e-12)  # slip
    np.testing.assert_allclose(res.contact[:, 2:4], contact[:, 2:4], rtol=0, atol=1e-9 * 10.0)
