"""Gain and selection arguments of the hybrid controllers (flexarm.control.laws.gains)."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.control.laws.gains import PositionIntegral, diag12, selection_diagonal
from flexarm.exceptions import InvalidInputError


def test_the_three_forms_of_a_gain_give_one_diagonal():
    d = np.random.default_rng(0).uniform(0, 5, 12)
    np.testing.assert_array_equal(diag12("K", d), d)
    np.testing.assert_array_equal(diag12("K", np.diag(d)), d)
    np.testing.assert_array_equal(diag12("K", 2.5), np.full(12, 2.5))
    out = diag12("K", d)
    out[0] = -1.0  # a copy: the caller's array is not the controller's
    assert d[0] >= 0


@pytest.mark.parametrize(
    "value", [np.ones(11), -np.ones(12), np.full(12, np.nan), np.ones((12, 12))]
)
def test_bad_gains_are_named(value):
    with pytest.raises(InvalidInputError, match="K_zi"):
        diag12("K_zi", value)


def test_the_selection_is_a_0_1_diagonal():
    s = np.r_[np.ones(6), np.zeros(6)]
    np.testing.assert_array_equal(selection_diagonal(np.diag(s)), s)
    for bad in (np.full(12, 0.5), np.ones(6), np.ones((12, 12))):
        with pytest.raises(InvalidInputError, match="selection"):
            selection_diagonal(bad)


def _outcome(convert, value):
    """What ``convert`` makes of ``value``: the array's bytes, or the error's field."""
    try:
        out = convert(value)
    except InvalidInputError as exc:
        return ("error", exc.field)
    return ("value", out.dtype, out.shape, out.tobytes(), out.flags.writeable)


def test_a_plain_gain_and_selection_are_what_the_full_conversion_makes():
    """The direct paths (a Python float gain; a tuple of 0.0/1.0) against the full one
    (the same number as a NumPy scalar, the same entries as an array), every edge."""
    big = float(np.finfo(float).max)
    for x in (0.0, -0.0, 2.5, 4.0, 5e-324, 1e300, big, -1.0, -5e-324, np.nan, np.inf, -np.inf):
        a, b = (
            _outcome(lambda v: diag12("K", v), x),
            _outcome(lambda v: diag12("K", v), np.float64(x)),
        )
        assert a == b, x
    rng = np.random.default_rng(1)
    for _ in range(20):
        s = tuple(float(v) for v in rng.integers(0, 2, 12))
        assert _outcome(selection_diagonal, s) == _outcome(selection_diagonal, np.array(s))
    for bad in ((0.5,) + (1.0,) * 11, (1.0,) * 11, (np.nan,) * 12, (True,) * 12, (1,) * 12):
        assert _outcome(selection_diagonal, bad) == _outcome(
            selection_diagonal, np.array(bad, float)
        )


# ------------------------------------------------- the K_zi integral as a term
def _integral(K_zi=2.0, limit=0.05, selection=None, period=0.01):
    from flexarm.control.laws.terms import LawSetup

    term = PositionIntegral(K_zi, limit)
    S = np.r_[np.ones(6), np.zeros(6)] if selection is None else selection
    term.setup(LawSetup(None, S, period, np.ones(6)))
    return term


def test_the_integral_sums_the_error_and_clamps_its_rate():
    """zeta_{k+1} = clip(zeta_k + T_s S e_z, +-r/K_zi): K_zi zeta ramps, then holds at r."""
    term = _integral(K_zi=2.0, limit=0.05, period=0.01)
    e = np.r_[0.5, -0.25, np.zeros(4), np.ones(6)]  # [m, rad]; the force rows are not integrated
    for k in range(1, 8):
        rate = term.rate(e)
        ramp = np.minimum(2.0 * 0.01 * k * np.abs(e[:2]), 0.05)  # [m/s]
        np.testing.assert_allclose(np.abs(rate[:2]), ramp, rtol=1e-14, atol=0)
        np.testing.assert_array_equal(rate[6:], 0.0)
    assert np.abs(rate[:2]).max() == pytest.approx(0.05, rel=1e-15)  # clamped
    term.hold = True  # the QP law at an active bound: held
    np.testing.assert_array_equal(term.rate(-e), rate)
    term.reset()
    assert not term.hold and not term.state.any()
    assert term.active and _integral(K_zi=0.0).active is False
    assert not _integral(selection=np.zeros(12)).active  # no position-controlled direction


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"K_zi": -1.0}, "K_zi"),
        ({"K_zi": np.ones(5)}, "K_zi"),
        ({"K_zi": np.full(12, np.nan)}, "K_zi"),
        ({"limit": 0.0}, "K_zi_limit"),
        ({"limit": np.inf}, "K_zi_limit"),
    ],
)
def test_bad_integral_input_is_named(kwargs, field):
    with pytest.raises(InvalidInputError) as err:
        PositionIntegral(**kwargs)
    assert err.value.field == field
