"""Every shipped example on every plant (flexarm.control.scenario: one loop for every plant).

Each ``examples/*.toml`` runs its own task (shortened to 0.3 s) on the rigid closed
chain (``"nonlinear"``), the compliant grasp and the linear ZOH model, or is refused
with the physical reason. What each plant must show is checked against something
independent of it:

* rigid: the grasp stays closed (the velocity-level closure of the semi-implicit step);
* compliant, with the paper's contact (mu = 0.2): Coulomb's law decides whether the
  box is held, :math:`\\mu(F_{n1} + F_{n2})` against its weight along the faces, and
  while it slides, its slip relative to the hands is :math:`\\tfrac12 a t^2` with
  :math:`a = g_t - \\mu(F_{n1} + F_{n2})/m`, less the hands' own measured motion;
  with a sticky contact (mu = 5) the same law says held, and it is held to the end;
* linear: the difference from the nonlinear plant, with every input of the task
  (motion and internal wrench) scaled by :math:`\\varepsilon`, has an even part
  :math:`D(\\varepsilon) + D(-\\varepsilon) - 2D(0)` of second order: it shrinks by 4
  when :math:`\\varepsilon` halves. (Its odd part is the semi-implicit Euler's own
  first-order error: tests/test_linear_plant.py.)
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from flexarm.contact import CompliantSystem, ContactParameters
from flexarm.control import run_experiment
from flexarm.control.config import build_pair, load_config
from flexarm.control.config.pair import config_controller
from flexarm.control.scenario.compliant import CompliantGrasp
from flexarm.exceptions import FlexarmWarning, InvalidInputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NAMES = (
    "adam_pair",
    "panda_limits",
    "panda_limits_fast",
    "panda_pair",
    "ur5_pair",
    "xarm7_friction",
)
#: Examples the linear plant refuses, with the word of the physical reason.
LINEAR_REFUSED = {"xarm7_friction": "Coulomb friction"}
DURATION = 0.3  # [s]


def test_the_list_is_every_shipped_example():
    assert tuple(sorted(p.stem for p in EXAMPLES.glob("*.toml"))) == NAMES


@pytest.fixture(scope="module")
def pairs():
    """Each example's configuration and pair, built once."""
    out = {}
    for name in NAMES:
        config = load_config(EXAMPLES / f"{name}.toml")
        out[name] = (config, build_pair(config))
    return out


def _run(pairs, name, plant="nonlinear", contact=None, **changes):
    """The example's own task, shortened (and ``changes``), on ``plant``."""
    config, pair = pairs[name]
    exp = dataclasses.replace(config.experiment, duration=DURATION, **changes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlexarmWarning)  # a large motion's deflections
        return run_experiment(
            pair.system,
            config.law,
            exp,
            servo=pair.servo,
            controller=config_controller(config),
            plant=plant,
            contact=contact,
        )


@pytest.mark.parametrize("name", NAMES)
def test_the_rigid_plant_keeps_the_grasp_closed(pairs, name):
    """The closure drift of the semi-implicit step is its second-order term, held by Baumgarte.

    The step closes the grasp at velocity level; a hand at distance ``L`` from a joint
    turning at :math:`\\dot\\theta` leaves the straight step by :math:`L\\dot\\theta^2\\Delta t^2/2`,
    and the Baumgarte term removes a share :math:`\\beta` of the error per step, so the error
    stays below :math:`n L \\dot\\theta_{max}^2 \\Delta t^2 / (2\\beta)` over an arm's ``n``
    joints (``L`` = 1 m bounds every shipped arm's reach). Measured: 0.3-0.8 times
    :math:`\\dot\\theta_{max}^2\\Delta t^2/\\beta`, for closures from 2e-9 to 1e-5 m.
    """
    config, pair = pairs[name]
    r = _run(pairs, name)
    assert r.t[-1] == pytest.approx(DURATION)
    exp = config.experiment
    n_arm = pair.system.fmodel.n_theta // 2
    bound = n_arm * 1.0 * np.abs(r.theta_dot).max() ** 2 * exp.physics_step**2
    assert r.closure.max() < bound / (2 * exp.baumgarte_beta)


def _coulomb(system, result):
    """``(margin [N], a [m/s^2], tangential unit gravity, face projector)`` at ``t = 0``.

    The patches' normals lie along the line between the grasp points; the weight's
    part along the faces, :math:`m g_t`, must be carried by friction
    :math:`\\mu (F_{n1} + F_{n2})` (the normal forces the held start reached).
    """
    obj = system.object
    p1, p2 = ((obj.placement * g).translation for g in obj.grasp_placements)
    n = (p2 - p1) / np.linalg.norm(p2 - p1)
    g = system.model.gravity.linear
    g_t = g - (g @ n) * n
    mu = ContactParameters().friction_coefficient
    f_n = result.column("F_n1")[0] + result.column("F_n2")[0]
    margin = mu * f_n - obj.mass * np.linalg.norm(g_t)
    a = np.linalg.norm(g_t) - mu * f_n / obj.mass
    return margin, a, g_t / np.linalg.norm(g_t), np.eye(3) - np.outer(n, n)


@pytest.mark.parametrize("name", NAMES)
def test_the_compliant_grasp_holds_or_drops_the_box_as_coulomb_says(pairs, name):
    system = pairs[name][1].system
    r = _run(pairs, name, plant="compliant")  # the paper's contact: k = 1e4 N/m, mu = 0.2
    margin, a, g_hat, faces = _coulomb(system, r)
    # Every example squeezes below its box's weight at mu = 0.2: the box slides out.
    assert margin < -0.5 and r.t[-1] < DURATION and r.column("held")[-1] == 0.0
    assert np.all(r.column("held")[:-1] == 1.0)
    # Relative to the hands, the box falls at a along the faces, less the hands' own
    # motion (their measured object frames). The law keeps squeezing while the box
    # slides (F_n drifts by a few %) and the bristle starts at its limit: 10 %.
    slip = np.maximum(r.column("slip_1"), r.column("slip_2"))
    moved = r.base.z[:, :3] - r.base.z[0, :3]
    predicted = np.linalg.norm((0.5 * a * r.t[:, None] ** 2 * g_hat - moved) @ faces, axis=1)
    early = (r.t > 0.02) & (slip < 0.8 * 0.5 * system.object.size[2])
    assert early.sum() >= 4
    np.testing.assert_allclose(slip[early], predicted[early], rtol=0.1, atol=2e-4)


@pytest.mark.parametrize("name", NAMES)
def test_a_sticky_compliant_grasp_holds_every_box(pairs, name):
    system = pairs[name][1].system
    sticky = ContactParameters(normal_stiffness=1e5, friction_coefficient=5.0)
    grasp = CompliantGrasp(CompliantSystem(system, sticky), pre_roll=0.2)
    r = _run(pairs, name, plant=grasp)
    mu = sticky.friction_coefficient
    f_n = r.column("F_n1")[0] + r.column("F_n2")[0]
    assert mu * f_n > 3 * system.object.mass * np.linalg.norm(system.model.gravity.linear)
    assert r.t[-1] == pytest.approx(DURATION) and np.all(r.column("held") == 1.0)


def _scaled(config, eps: float):
    """The task's inputs scaled by ``eps``: motion (reversed for eps < 0) and internal wrench."""
    exp = config.experiment
    wrench = {}
    for key in ("internal_force", "internal_moment"):
        value = np.asarray(getattr(exp, key), dtype=float) * eps
        wrench[key] = tuple(value) if value.ndim else float(value)
    direction = tuple(np.sign(eps or 1.0) * np.asarray(exp.motion_direction, dtype=float))
    return dict(
        motion_distance=abs(eps) * exp.motion_distance, motion_direction=direction, **wrench
    )


def _difference(pairs, name, eps: float) -> np.ndarray:
    """Linear minus nonlinear: task positions and internal wrenches per sample."""
    changes = _scaled(pairs[name][0], eps)
    lin = _run(pairs, name, plant="linear", **changes)
    non = _run(pairs, name, **changes)
    return np.hstack([lin.z[:, :6] - non.z[:, :6], lin.h[:, 6:] - non.h[:, 6:]])


@pytest.mark.parametrize("name", NAMES)
def test_the_linear_plant_differs_from_the_nonlinear_one_at_second_order(pairs, name):
    if name in LINEAR_REFUSED:
        with pytest.raises(InvalidInputError, match=LINEAR_REFUSED[name]) as info:
            _run(pairs, name, plant="linear")
        assert info.value.field == "plant" and "joint" in str(info.value)
        return
    eps = 0.2
    D = {e: _difference(pairs, name, e) for e in (0.0, eps, -eps, eps / 2, -eps / 2)}
    even = [np.abs(D[e] + D[-e] - 2 * D[0.0]).max(axis=0) for e in (eps, eps / 2)]
    # Positions [m] and wrenches [N, N m] separately: each its largest component.
    for sl in (slice(0, 6), slice(6, 12)):
        big, small = even[0][sl].max(), even[1][sl].max()
        # The next even term is quartic: the ratio is 4 (1 + O(eps^2)); measured 4.00
        # on every example, +-12 % allows a quartic term 1/8 of the quadratic at eps.
        assert 3.5 < big / small < 4.5, (name, sl, big, small)
