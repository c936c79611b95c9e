"""The modal table as text (control/outputs/mode_table.py): each column what its heading says.

A table is built from known eigenvalues (an oscillatory pair, a real decaying
one, a real growing one, a rigid zero), so every printed cell can be checked
against its definition: f = |s|/2 pi, zeta = -Re s/|s|, decay rate -Re s, |z|.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from flexarm.control.outputs.mode_table import (
    COLUMNS,
    NOT_APPLICABLE,
    column_values,
    format_modal_table,
)
from flexarm.modes import continuous_modes, mode_character

S = np.array([-0.5 + 60.0j, -0.5 - 60.0j, -12.0, 3.0, 0.0])


@pytest.fixture(scope="module")
def table():
    rng = np.random.default_rng(7)
    return continuous_modes("servo", S, rng.normal(size=(6, S.size)))


class _Character:
    def label(self, i):
        return f"shares of mode {i + 1}"


def test_kinds_and_columns(table):
    assert table.kinds == ("rigid", "real", "real", "oscillatory")
    text = format_modal_table(table, _Character(), indent="")
    f, zeta = column_values(text, "f [Hz]"), column_values(text, "zeta [-]")
    decay = column_values(text, "decay rate [1/s]")
    s = table.eigenvalues
    for i, kind in enumerate(table.kinds):
        if kind == "oscillatory":
            # Printed to 4 and 5 decimals: half a unit of the last digit.
            assert f[i] == pytest.approx(abs(s[i]) / (2 * np.pi), abs=5e-5)
            assert zeta[i] == pytest.approx(-s[i].real / abs(s[i]), abs=5e-6)
        else:  # a real or rigid mode has no frequency and no damping ratio
            assert np.isnan(f[i]) and np.isnan(zeta[i])
        assert decay[i] == pytest.approx(0.0 if kind == "rigid" else -s[i].real, abs=5e-5)
    grows = int(np.flatnonzero(s.real > 0)[0])
    assert decay[grows] < 0  # the growing real mode: a negative decay rate


def test_rigid_modes_list_no_shares(table):
    lines = format_modal_table(table, _Character(), indent="").splitlines()[1:]
    for line, kind in zip(lines, table.kinds, strict=True):
        assert line.endswith(NOT_APPLICABLE) == (kind == "rigid"), line
        assert ("shares of mode" in line) == (kind != "rigid")


def test_one_number_format_per_column(table):
    text = format_modal_table(table, None, indent="")
    for heading, _, fmt in COLUMNS[2:]:
        decimals = int(fmt[1])
        start = text.index(heading)
        cells = [line[start : start + len(heading)].strip() for line in text.splitlines()[1:]]
        numbers = [c for c in cells if c != NOT_APPLICABLE]
        assert numbers, heading
        assert all(re.fullmatch(rf"-?\d+\.\d{{{decimals}}}", c) for c in numbers), (heading, cells)


def test_discrete_tables_add_abs_z():
    z = np.exp(S[:3] * 0.01)
    from flexarm.modes import discrete_modes

    t = discrete_modes("loop", z, np.eye(3), 0.01)
    text = format_modal_table(t, None, indent="")
    np.testing.assert_allclose(column_values(text, "|z| [-]"), t.magnitudes, atol=5e-7)


def test_adam_table_with_its_character(adam):
    from flexarm.control.scenario.linear_loop import modal_analysis

    analysis = modal_analysis(adam)
    char = mode_character(adam.fmodel, analysis.servo.shapes, analysis.linearization.point.q)
    text = format_modal_table(analysis.servo, char)
    assert "twist" in text.splitlines()[0] and "out-of-plane bending" in text.splitlines()[0]
    got = column_values(text.replace("\n  ", "\n")[2:], "f [Hz]")
    for g, f, k in zip(got, analysis.servo.frequencies, analysis.servo.kinds, strict=True):
        assert np.isnan(g) if k != "oscillatory" else g == pytest.approx(f, abs=5e-5)
