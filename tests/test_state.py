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

from flexarm.state import SystemState

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
