"""The kernel's dense wrist-sensor solve on the tree step (kernel/src/sensors.cpp).

With the tree step (the default) the dense sensor solve takes ``nonLinearEffects``,
the zero-acceleration ``forwardKinematics`` and ``crba`` in one pass of its own over the
step's forward pass (``dense_sensor_passes``: Pinocchio's formulas, verbatim, on the
placements, joint Jacobians and body inertias the step computed). With
``step_solver="proxsuite"`` the kernel calls Pinocchio's three algorithms themselves, so
the two kernels hand ProxSuite the same KKT system only if those passes are Pinocchio's
to the bit; at the same states the two give the same sensors.

Bit for bit is what the section-6 CSVs need (docs/kernel.md): on x86-64 the kernel is
compiled without ``-march`` (SSE2, no fused multiply-add), as Pinocchio's wheels are, and
the same formulas round the same. Elsewhere a compiler may contract ``a * b + c`` in one
build and not the other, and the comparison falls back to rounding: ~100 ulp of each
quantity's scale.
"""

from __future__ import annotations

import platform

import numpy as np
import pytest

from flexarm import kernel as fk
from flexarm.adam.system import adam_system

pytestmark = pytest.mark.skipif(not fk.AVAILABLE, reason=f"no kernel: {fk.UNAVAILABLE_REASON}")
BIT_FOR_BIT = platform.machine().lower() in ("x86_64", "amd64")
ROUND = 100 * np.finfo(float).eps


@pytest.fixture(
    scope="module",
    params=[{}, {"constrained": ("x", "y", "rz")}, {"model": "beam2"}, {"model": "precise"}],
    ids=["paper", "planar_grasp", "beam2", "precise"],
)
def system(request):
    return adam_system(**request.param)


def _same(a, b, name):
    a, b = np.asarray(a), np.asarray(b)
    if BIT_FOR_BIT:
        assert a.tobytes() == b.tobytes(), f"{name}: largest difference {np.max(np.abs(a - b))}"
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=ROUND * max(1.0, np.max(np.abs(b))))


def _check_sensors(system, states):
    """Both kernels' dense sensor solves at the given states, in turn (warm-started)."""
    tree = fk.StepKernel(system, 1e-3, sensor_solver="proxsuite")
    dense = fk.StepKernel(system, 1e-3, step_solver="proxsuite", sensor_solver="proxsuite")
    for q, v, tau in states:
        tree.set_state(q, v)
        dense.set_state(q, v)
        a, b = tree.sense(tau), dense.sense(tau)
        for name in ("ddq", "f_r", "f_b", "f_h"):
            _same(getattr(a, name), getattr(b, name), name)
        assert a.rank == b.rank


def test_the_fused_passes_give_pinocchios_sensors(system, drifted_state):
    """Three states in turn: the first solve of each kernel's QP and two warm-started ones.

    Every model has massless bodies (the link models' intermediate joints), whose world
    inertia the step's pass leaves zero and crba acts to the world: the fused pass does
    crba's there.
    """
    model = system.model
    assert any(model.inertias[j].mass == 0.0 for j in range(1, model.njoints))
    states = []
    for seed in (1, 2, 3):
        q, v, rng = drifted_state(system, seed)
        states.append((q, v, rng.standard_normal(system.fmodel.n_theta)))
    _check_sensors(system, states)


def test_the_fused_passes_read_the_steps_own_forward_pass(adam, drifted_state):
    """After steps the sensors use the placements of the step's last forward pass (the
    scenario's case), not those of set_state: the same sensors as Pinocchio's passes there."""
    q, v, rng = drifted_state(adam, 4)
    kern = fk.StepKernel(adam, 1e-3)
    kern.set_state(q, v)
    tau = rng.standard_normal(adam.fmodel.n_theta)
    dense = fk.StepKernel(adam, 1e-3, step_solver="proxsuite", sensor_solver="proxsuite")
    for _ in range(3):
        kern.advance(15, tau, np.ones(adam.fmodel.n_theta), np.zeros(adam.fmodel.n_theta))
        a = kern.sense(tau)
        dense.set_state(kern.q, kern.v)
        b = dense.sense(tau)
        for name in ("ddq", "f_r", "f_h"):
            _same(getattr(a, name), getattr(b, name), name)
