"""SystemState's terms read on first use (flexarm.state) against Pinocchio's pass run directly.

The mass matrix, the nonlinear terms and the object frames' bias accelerations
are read from the state's ``computeAllTerms`` pass when first asked for; they
must be the numbers that pass gives (the same algorithm on the same inputs: bit
for bit), also after the physics step overwrote the pass's mass matrix.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexarm.integrator import SemiImplicitEuler
from flexarm.state import SystemState

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
EPS = np.finfo(float).eps


def direct_terms(system, q, v):
    """M (symmetric), h + g and the object frames' classical accelerations, from one pass."""
    model = system.model
    data = model.createData()
    pin.computeAllTerms(model, data, q, v)
    M = np.triu(data.M) + np.triu(data.M, 1).T
    bias = np.array(
        [
            pin.getFrameClassicalAcceleration(model, data, a.object_frame, LWA).vector
            for a in system.arms
        ]
    )
    return M, data.nle.copy(), bias


@pytest.fixture(scope="module")
def moving(adam):
    rng = np.random.default_rng(7)
    q = adam.q0 + 0.02 * rng.standard_normal(adam.nq)
    return q, 0.3 * rng.standard_normal(adam.nv)


def _assert_direct_terms(state, system, q, v):
    """The state's M, nle and bias are a direct pass's at (q, v), bit for bit."""
    M, nle, bias = direct_terms(system, q, v)
    np.testing.assert_array_equal(state.M, M)
    np.testing.assert_array_equal(state.nle, nle)
    np.testing.assert_array_equal(state.bias_object, bias)


def test_the_terms_are_those_of_the_pass(adam, moving):
    q, v = moving
    state = SystemState(adam, q, v)
    _assert_direct_terms(state, adam, q, v)


def test_an_update_refreshes_the_terms(adam, moving):
    q, v = moving
    state = SystemState(adam)
    state.M, state.nle, state.bias_object  # noqa: B018 (read at q0)
    state.update(q, v)
    _assert_direct_terms(state, adam, q, v)


def test_the_terms_survive_an_overwritten_matrix(adam, moving):
    """A step that overwrote the pass's matrix and failed: the state reads the pass again."""
    q, v = moving
    state = SystemState(adam, q, v)
    tree, diag = state.tree_matrix()
    tree *= 1e3
    diag += 1.0
    _assert_direct_terms(state, adam, q, v)
    np.testing.assert_array_equal(state.M, state.M.T)


@pytest.mark.parametrize("system_name", ["adam", "ur5_pair"])
def test_the_step_pass_reads_as_the_full_pass(request, system_name):
    """The physics step's own pass (crba, nonLinearEffects; DirectStep.advance, handed to the
    state by set_stepped): the object frames' Jacobians and placements and the closure error
    are computeAllTerms's bit for bit (the same kinematics recursion, closure_of's
    arithmetic), its h + g to rounding; every term read afterwards is the full pass's."""
    system = request.getfixturevalue(system_name)
    rng = np.random.default_rng(11)
    q0 = system.q0 + 0.02 * rng.standard_normal(system.nq)
    v0 = 0.3 * rng.standard_normal(system.nv)
    step = SystemState(system, q0, v0)
    integrator = SemiImplicitEuler(system, 1e-3)
    assert integrator._direct.advance(step, 1, None, None, None, None, False).steps == 1
    q, v = step.q, step.v
    assert not np.array_equal(q, q0)
    full = SystemState(system, q, v)
    for a, b in zip(step.object_jacobians, full.object_jacobians, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(step.transform_object_to_world, full.transform_object_to_world, strict=True):
        np.testing.assert_array_equal(a.homogeneous, b.homogeneous)
    np.testing.assert_array_equal(step.closure_error(), full.closure_error())
    tree, _ = step.tree_matrix()  # the step reads (and overwrites) the pass's upper triangle
    np.testing.assert_array_equal(np.triu(tree), np.triu(full.tree_matrix()[0]))
    # h + g: the same sums of the bodies' terms in another order, nv roundings of the largest
    nle = step.data.nle
    scale = np.max(np.abs(full.nle))
    np.testing.assert_allclose(nle, full.nle, rtol=0, atol=system.nv * EPS * scale)
    _assert_direct_terms(step, system, q, v)
    np.testing.assert_array_equal(step.J_hand, full.J_hand)
