"""Modal analysis of the closed chain: locked joints, servo only, sampled loop.

Independent formulation, built here: the object as a free-flyer
(:class:`flexarm.reference.FreeFlyerReference`'s model), its two welds as the
difference of the LOCAL Jacobians of the hand frame and of the object's grasp
frame, and a generalised eigenproblem on the null space of those weld Jacobians
(:func:`scipy.linalg.null_space`). No part of :mod:`flexarm.linearize` or
:mod:`flexarm.modes` is used for it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

from flexarm import FlexibleLinkSpec, make_flexible
from flexarm.adam.arm import adam_arm_armature
from flexarm.adam.params import PARAMS
from flexarm.adam.system import adam_configuration, adam_system
from flexarm.cli import main
from flexarm.control.outputs.mode_plot import chain_points, mode_scale, plot_mode_shapes
from flexarm.control.scenario.linear_loop import (
    experiment_controller,
    k_hp_stability_limit,
    modal_analysis,
    sampled_loop,
)
from flexarm.control.scenario.linear_plant import LinearPlant
from flexarm.control.scenario.run import Experiment, run_experiment
from flexarm.control.scenario.servo import VelocityServo
from flexarm.cooperative import CooperativeSystem, box_between_hands, combine_urdfs
from flexarm.exceptions import InvalidInputError
from flexarm.linearize import linearize, rest_operating_point
from flexarm.model import FlexibleModel
from flexarm.modes import locked_modes, servo_modes
from flexarm.reference import FreeFlyerReference

GAIN = VelocityServo.adam().gain


def free_flyer_reduced(system, q, keep_theta: bool, servo_gain=None):
    """Mass, damping and spring stiffness on the null space of the free-flyer welds."""
    ref = FreeFlyerReference(system)
    model, data = ref.model, ref.model.createData()
    qf, _ = ref.configuration(q, np.zeros(system.nv))
    M = pin.crba(model, data, qf)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(model, data, qf)
    rows = []
    for cm in ref.constraint_models:
        J1 = cm.joint1_placement.inverse().action @ pin.getJointJacobian(
            model, data, cm.joint1_id, pin.LOCAL
        )
        J2 = cm.joint2_placement.inverse().action @ pin.getJointJacobian(
            model, data, cm.joint2_id, pin.LOCAL
        )
        rows.append(J1 - J2)
    J = np.vstack(rows)
    fm = system.fmodel
    n_arm = system.nv
    K = np.zeros((model.nv, model.nv))
    D = np.zeros((model.nv, model.nv))
    K[:n_arm, :n_arm] = fm.K
    if servo_gain is not None:
        D[:n_arm, :n_arm] = fm.C + fm.L @ np.diag(servo_gain) @ fm.L.T
    obj = np.arange(n_arm, model.nv)
    keep = (
        np.concatenate([np.arange(n_arm), obj]) if keep_theta else np.concatenate([fm.e_idx_v, obj])
    )
    N = scipy.linalg.null_space(J[:, keep], rcond=1e-9)
    sub = np.ix_(keep, keep)
    return N.T @ M[sub] @ N, N.T @ D[sub] @ N, N.T @ K[sub] @ N


@pytest.fixture(scope="module")
def adam_lin(adam):
    point = rest_operating_point(adam, GAIN)
    return adam, linearize(adam, point)


@pytest.fixture(scope="module")
def ur5_lin(ur5_pair):
    point = rest_operating_point(ur5_pair, np.full(ur5_pair.fmodel.n_theta, 15.0))
    return ur5_pair, linearize(ur5_pair, point)


@pytest.mark.parametrize("case", ["adam_lin", "ur5_lin"])
def test_locked_modes_match_free_flyer_formulation(case, request):
    system, lin = request.getfixturevalue(case)
    M, _, K = free_flyer_reduced(system, lin.point.q, keep_theta=False)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    expected = np.sqrt(w2) / (2 * np.pi)
    table = locked_modes(lin, system)
    assert table.frequencies.size == expected.size > 0
    np.testing.assert_allclose(table.frequencies, expected, rtol=1e-6)
    assert all(k == "oscillatory" for k in table.kinds)


def test_servo_modes_match_free_flyer_quadratic_eigenproblem(adam_lin):
    """Servo on, controller off: (M s^2 + D s + K) phi = 0 on the free-flyer null space.

    At ADAM's rest state the joints carry no gravity torque and the internal force
    is zero, so springs and servo damping are the whole linear model.
    """
    system, lin = adam_lin
    M, D, K = free_flyer_reduced(system, lin.point.q, keep_theta=True, servo_gain=GAIN)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    companion = np.block([[-Minv @ D, -Minv @ K], [np.eye(n), np.zeros((n, n))]])
    s_ref = np.linalg.eigvals(companion)
    table = servo_modes(lin)
    ref_table = [s for s in s_ref if s.imag >= -1e-9 and abs(s) > 1e-6]
    ours = [s for s, k in zip(table.eigenvalues, table.kinds, strict=True) if k != "rigid"]
    key = lambda s: (round(abs(s), 6), s.imag)  # noqa: E731
    np.testing.assert_allclose(sorted(ours, key=key), sorted(ref_table, key=key), rtol=1e-6)
    n_rigid = sum(k == "rigid" for k in table.kinds)
    assert n_rigid == int(np.sum(np.abs(s_ref) < 1e-6)) == 3  # planar pose of the object


@pytest.fixture(scope="module")
def one_station_pair():
    """ADAM arms with only link 3 flexible and a planar grasp (x, y, rz constrained).

    With the joints locked, each hand can move only out of the plane, on its
    link-3 z spring: one clamped station per arm.
    """
    spec = FlexibleLinkSpec("link3", 0.359, 288.1, GJ=224.32, mass=0.7, damping_ratio=0.02)
    urdf = make_flexible("urdf/adam_arm.urdf", [spec])
    bases = [pin.SE3(np.eye(3), np.asarray(p, float)) for p in PARAMS.value("base_positions")]
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], bases)).model
    q = adam_configuration(probe, PARAMS)
    obj = box_between_hands(
        probe, q, ("arm1_grasp", "arm2_grasp"), PARAMS.value("object_mass"), (0.1, 0.2, 0.1)
    )
    armature = {**adam_arm_armature(PARAMS, "arm1_"), **adam_arm_armature(PARAMS, "arm2_")}
    return CooperativeSystem(
        [urdf, urdf],
        bases,
        ("grasp", "grasp"),
        obj,
        q,
        armature=armature,
        gravity=PARAMS.value("gravity"),
        constrained=("x", "y", "rz"),
    )


def test_single_clamped_station_is_sqrt_k_over_m(one_station_pair):
    system = one_station_pair
    lin = linearize(system, rest_operating_point(system, GAIN))
    table = locked_modes(lin, system)
    model = system.model
    data = model.createData()
    pin.computeSubtreeMasses(model, data)
    expected = []
    for s in system.fmodel.springs:
        if s.axis == "z":  # the z spring of each arm
            m = data.mass[model.getJointId(s.joint)]
            expected.append(np.sqrt(s.stiffness / m) / (2 * np.pi))
    assert len(expected) == 2
    np.testing.assert_allclose(table.frequencies, sorted(expected), rtol=1e-9)


# ------------------------------------------------------------------ sampled loop
@pytest.fixture(scope="module")
def adam_plant(adam_lin):
    system, lin = adam_lin
    return LinearPlant(system, lin, PARAMS.value("control_period"))


@pytest.mark.parametrize("law", ["paper", "integral"])
def test_sampled_loop_with_paper_gains_is_stable(adam_plant, law):
    loop = sampled_loop(adam_plant, experiment_controller(adam_plant.system, GAIN, None, law))
    z = np.linalg.eigvals(loop.Phi)
    assert np.all(np.abs(z) < 1)
    # The force loop's sampled pole at z = -K_hp (the servo needs a velocity error).
    assert np.min(np.abs(z + PARAMS.value("K_hp"))) < 1e-6 or law == "integral"


def force_growth(system, K_hp, law):
    """Late / early amplitude of the sample-to-sample change of the internal forces."""
    exp = Experiment(
        K_hp=K_hp, duration=1.0, motion_distance=0.0, internal_force=0.1, internal_moment=0.01
    )
    r = run_experiment(system, law, exp)
    f = np.column_stack([r.column(c) for c in ("F_rx", "F_ry", "N_rz")])
    d = np.max(np.abs(np.diff(f, axis=0)), axis=1)
    return d[-10:].max() / d[5:15].max()


@pytest.mark.parametrize("law", ["paper", "integral"])
def test_k_hp_limit_agrees_with_nonlinear_divergence(adam, adam_plant, law):
    limit = k_hp_stability_limit(adam_plant, GAIN, law=law, tol=1e-3)
    assert 0.5 < limit < 2.0
    assert force_growth(adam, 0.9 * limit, law) < 1.0  # the nonlinear run settles
    assert force_growth(adam, 1.1 * limit, law) > 1.0  # ... and diverges 10 % above


def test_stability_limit_bracket_error(adam_plant):
    from flexarm.exceptions import ConvergenceError

    with pytest.raises(ConvergenceError, match="bracket"):
        k_hp_stability_limit(adam_plant, GAIN, bracket=(0.1, 0.5))


# ------------------------------------------------------------------ outputs
@pytest.mark.parametrize("model", ["paper", "beam"])
def test_cli_modes_json_matches_function(tmp_path, capsys, model):
    out = tmp_path / "modes.json"
    assert main(["modes", "--model", model, "--json", str(out)]) == 0
    stdout = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["model"] == model
    ref = modal_analysis(adam_system(model=model))
    for case in ("locked", "servo", "loop"):
        got = [m["frequency_hz"] for m in data[case]["modes"]]
        np.testing.assert_allclose(got, getattr(ref, case).frequencies, rtol=1e-9)
    # The printed table carries >= 4 significant digits of the first locked frequency.
    f1 = ref.locked.frequencies[0]
    assert f"{f1:.4g}"[:5] in stdout
    assert "joints locked" in stdout and "sampled loop" in stdout
    # Each locked mode's character: strain-energy shares of every link, summing to 1.
    for row in data["locked"]["modes"]:
        char = row["character"]
        assert set(char) == {f"arm{a}_link{k}" for a in (1, 2) for k in (3, 5)}
        assert sum(sum(kinds.values()) for kinds in char.values()) == pytest.approx(1.0, abs=1e-12)
    assert "out-of-plane" in stdout and "in-plane" in stdout


def test_cli_modes_rejects_unknown_model(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["modes", "--model", "nonsense"])
    assert exc.value.code != 0 and "--model" in capsys.readouterr().err


def test_mode_shape_geometry_is_first_order_in_the_shape(adam_lin):
    system, lin = adam_lin
    table = locked_modes(lin, system)
    shape = np.real(table.shapes[:, 0])
    alpha = mode_scale(system, lin.point.q, shape, 1e-4)
    rest = chain_points(system, lin.point.q)
    moved = chain_points(system, pin.integrate(system.model, lin.point.q, alpha * shape))
    largest = max(np.max(np.linalg.norm(b - a, axis=1)) for a, b in zip(rest, moved, strict=True))
    np.testing.assert_allclose(largest, 1e-4, rtol=1e-3)


def test_mode_shape_figure(adam_lin, tmp_path):
    system, lin = adam_lin
    table = servo_modes(lin)
    path = tmp_path / "modes.png"
    fig = plot_mode_shapes(system, lin.point.q, table, n_modes=3, path=path)
    assert path.stat().st_size > 10_000
    assert len(fig.axes) == 6
    assert "Hz" in fig.axes[0].get_title()
    with pytest.raises(InvalidInputError, match="n_modes"):
        plot_mode_shapes(system, lin.point.q, table, n_modes=0)


# ------------------------------------------------------------------ any pair, one arm
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ur5_config_modes(tmp_path_factory):
    """``flexarm modes examples/ur5_pair.toml --json``: printed text and the JSON."""
    out = tmp_path_factory.mktemp("modes") / "ur5.json"
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert main(["modes", str(REPO / "examples" / "ur5_pair.toml"), "--json", str(out)]) == 0
    return text.getvalue(), json.loads(out.read_text())


def test_cli_modes_of_the_ur5_configuration_match_the_free_flyer_formulation(ur5_config_modes):
    """The configuration's closed chain, locked: the independent eigenproblem, ADAM's tolerance."""
    from flexarm.control.config import build_pair, load_config

    _, data = ur5_config_modes
    pair = build_pair(load_config(REPO / "examples" / "ur5_pair.toml"))
    q = rest_operating_point(pair.system, pair.servo.gain).q
    M, _, K = free_flyer_reduced(pair.system, q, keep_theta=False)
    expected = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    got = [m["frequency_hz"] for m in data["locked"]["modes"]]
    assert len(got) == expected.size > 0
    np.testing.assert_allclose(got, expected, rtol=1e-6)
    assert data["system"].endswith("ur5_pair.toml") and {"servo", "loop"} <= set(data)


def test_cli_modes_of_a_configuration_print_what_the_json_holds(ur5_config_modes):
    from flexarm.control.outputs.mode_table import column_values

    text, data = ur5_config_modes
    assert "sampled loop with the hybrid controller (integral law, 10 ms)" in text
    block = text.split("joints locked\n")[1].split("\n\n")[0]
    lines = [line[2:] for line in block.splitlines()]
    printed = column_values("\n".join(lines), "f [Hz]")
    np.testing.assert_allclose(
        printed, [m["frequency_hz"] for m in data["locked"]["modes"]], atol=5e-5
    )  # printed to 4 decimals
    radius = float(text.split("spectral radius: ")[1].split()[0])
    assert radius == pytest.approx(data["loop_spectral_radius"], abs=5e-7)


def test_panda_configurations_loop_radius_is_the_sweeps(tmp_path, capsys):
    """modes' sampled-loop radius and the sweep's linear verdict: two code paths, one loop."""
    from flexarm.control.config import build_pair, load_config
    from flexarm.control.sweep.linear import sampled_loop_radius

    path = REPO / "examples" / "panda_pair.toml"
    out = tmp_path / "panda.json"
    assert main(["modes", str(path), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    config = load_config(path)
    pair = build_pair(config)
    radius = sampled_loop_radius(
        pair.system, "panda", pair.servo.gain, config.experiment, "integral"
    )
    assert data["loop_spectral_radius"] == pytest.approx(radius, rel=1e-9)
    assert 0.0 < radius < 1.0


def test_cli_modes_of_one_arm_are_adams_from_its_urdf_and_spec(tmp_path, capsys):
    """The ADAM arm named by URDF and spec at the experiment's posture, against adam_arm_model."""
    from flexarm.adam.arm import adam_arm_model
    from flexarm.mechanics import locked_joint_modes, static_equilibrium

    posture = ",".join(
        f"{n}={v!r}"
        for n, v in zip(PARAMS.value("joint_names"), PARAMS.value("posture_arm1"), strict=True)
    )
    out = tmp_path / "arm.json"
    args = ["flexarm:urdf/adam_arm.urdf", "--spec", "flexarm:urdf/adam_arm_spec.toml"]
    assert main(["modes", *args, "--posture", posture, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    fm = adam_arm_model()
    q = fm.neutral()
    q[fm.theta_idx_v] = PARAMS.value("posture_arm1")
    ref = locked_joint_modes(fm, static_equilibrium(fm, q).q).frequencies
    got = [m["frequency_hz"] for m in data["locked"]["modes"]]
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    assert set(data) >= {"system", "posture", "locked"} and "servo" not in data
    text = capsys.readouterr().out
    assert "joints locked" in text and "link3 in-plane" in text


def test_cli_modes_of_adams_configuration_are_the_defaults(tmp_path, capsys):
    """No argument and flexarm:examples/adam_pair.toml: two code paths to one pair's tables."""
    a, b = tmp_path / "default.json", tmp_path / "config.json"
    assert main(["modes", "--json", str(a)]) == 0
    assert main(["modes", "flexarm:examples/adam_pair.toml", "--json", str(b)]) == 0
    default, config = json.loads(a.read_text()), json.loads(b.read_text())
    for case in ("locked", "servo", "loop"):
        for x, y in zip(default[case]["modes"], config[case]["modes"], strict=True):
            assert x["kind"] == y["kind"]
            np.testing.assert_allclose(x["frequency_hz"], y["frequency_hz"], rtol=1e-9, atol=1e-12)
    assert default["loop_spectral_radius"] == pytest.approx(
        config["loop_spectral_radius"], rel=1e-9
    )


def test_cli_modes_of_a_configured_pair_with_flexible_joints(tmp_path, capsys):
    """``flexarm modes CONFIG.toml``: the pair's four tables (motors free too) as modal_analysis."""
    from pathlib import Path

    from flexarm.control.config import build_pair, load_config

    path = Path(__file__).resolve().parents[1] / "examples" / "ur5_joints.toml"
    out = tmp_path / "modes.json"
    assert main(["modes", str(path), "--json", str(out)]) == 0
    stdout = capsys.readouterr().out
    data = json.loads(out.read_text())
    config = load_config(path)
    pair = build_pair(config)
    ref = modal_analysis(
        pair.system, servo=pair.servo, experiment=config.experiment, law=config.law
    )
    for case in ("locked", "servo", "free", "loop"):
        got = [m["frequency_hz"] for m in data[case]["modes"]]
        np.testing.assert_allclose(got, getattr(ref, case).frequencies, rtol=1e-9, atol=1e-12)
    joints = {
        f"arm{a}_{j}"
        for a in (1, 2)
        for j in ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
    }
    for row in data["free"]["modes"]:
        assert joints <= set(row["character"])  # every joint spring is a member
    assert "motors free (no servo)" in stdout and "twist, joint)" in stdout
    assert main(["modes", "--spec", str(path)]) == 2  # --spec belongs to a URDF
    assert "--spec" in capsys.readouterr().err
