"""The one checked conversion of numbers and the depth of nested data (flexarm.input_numbers).

Issue 30's number and nesting classes: ``[servo] gear_ratio = "abc"``, a table
where a number belongs (``K_sp = {a = 1.0}``), integers of hundreds of digits
(``OverflowError``), arrays nested thousands deep (``RecursionError``), a
complex or boolean array taken as a real one: each is now one
:class:`~flexarm.exceptions.InvalidInputError` naming its field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st

from flexarm.cli import main
from flexarm.exceptions import InvalidInputError, InvalidSpecError
from flexarm.input_checks import (
    _checked_positive,
    as_finite_vector,
    check_integer,
    check_positive,
    check_real,
)
from flexarm.input_numbers import MAX_DEPTH, MAX_MAGNITUDE, check_tree, checked_number, text_depth

REPO = Path(__file__).resolve().parents[1]
ADAM_PAIR = REPO / "examples" / "adam_pair.toml"
SPEC = REPO / "urdf" / "adam_arm_spec.toml"
SETTINGS = settings(max_examples=40)  # the rest: conftest's profile


def _config(tmp_path, old: str, new: str) -> Path:
    text = ADAM_PAIR.read_text()
    assert old in text
    path = tmp_path / "pair.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _error(argv, capsys) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error: ") and "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.parametrize(
    ("old", "new", "field", "says"),
    [
        ("gear_ratio = [100.0, 100.0, 100.0]", 'gear_ratio = "abc"', "servo.gear_ratio", "text"),
        ("K_sp = [0.2, 0.1, 0.015]", "K_sp = {a = 1.0}", "servo.K_sp", "a table"),
        ("K_sp = [0.2, 0.1, 0.015]", "K_sp = [0.2, true, 0.015]", "servo.K_sp[1]", "boolean"),
        ("duration = 6.0 ", "duration = 1" + "0" * 300 + " ", "task.duration", "magnitude"),
        ("duration = 6.0 ", "duration = 1" + "0" * 5000 + " ", "config", "4300 digits"),
        ("duration = 6.0 ", "duration = 1e400 ", "task.duration", "finite"),
        ("duration = 6.0 ", "duration = nan ", "task.duration", "finite"),
        ("K_zp = 4.0 ", "K_zp = " + "[" * 5000 + "]" * 5000 + " ", "config", "nested"),
        ("K_zp = 4.0 ", "K_zp = " + "{a = " * 3000 + "1" + "}" * 3000 + " ", "config", "nested"),
        ("mass = 0.5 ", "mass = [[1]] ", "object.mass", "a mass"),
    ],
    ids=[
        "text",
        "table",
        "bool-in-list",
        "301-digit",
        "5001-digit",
        "1e400",
        "nan",
        "deep-arrays",
        "deep-tables",
        "list-mass",
    ],
)
def test_a_configuration_value_is_one_error_naming_it(tmp_path, capsys, old, new, field, says):
    err = _error(["run", _config(tmp_path, old, new), "--out", tmp_path / "o"], capsys)
    assert f"error: {field}" in err and says in err, err


def test_a_spec_file_number_names_its_link(tmp_path):
    from flexarm.spec import load_specs

    bad = tmp_path / "spec.toml"
    bad.write_text(SPEC.read_text().replace("EI = 288.1", "EI = 1" + "0" * 400, 1))
    with pytest.raises(InvalidSpecError) as err:
        load_specs(bad)
    assert err.value.field == "link[0].EI" and "digits" in str(err.value)


@pytest.mark.parametrize(
    ("value", "says"),
    [
        (10**400, "magnitude"),
        (10**5000, "digits"),  # Python cannot even print it: shown by its size
        ("0.1", "text"),
        (True, "a boolean"),
        (np.bool_(False), "a boolean"),
        (1 + 2j, "complex"),
        (None, "None"),
        ({"a": 1.0}, "a table"),
        ([1.0], "a list"),
        (float("inf"), "finite"),
        (1e13, "magnitude"),
    ],
    ids=lambda v: type(v).__name__ if not isinstance(v, str) else v[:10],
)
def test_checked_number_refuses_by_kind(value, says):
    for check in (checked_number, check_real, check_positive):
        with pytest.raises(InvalidInputError) as err:
            check("x", value)
        assert err.value.field == "x" and says in str(err.value), str(err.value)


def test_checked_number_keeps_integers_and_numpy_scalars():
    assert checked_number("x", 10**12) == 10**12 and isinstance(checked_number("x", 7), int)
    assert checked_number("x", np.float32(0.5)) == 0.5
    assert checked_number("x", np.array(3.0)) == 3.0
    assert check_integer("n", 2**53) == 2**53
    with pytest.raises(InvalidInputError):
        check_integer("n", 2**53 + 1)


@pytest.mark.parametrize(
    "value",
    [[True, 1.0, 2.0], np.array([True, False, True]), [1 + 0j, 2.0, 3.0], ["1", 2.0, 3.0]],
    ids=["bool-list", "bool-array", "complex", "text"],
)
def test_a_complex_or_boolean_array_is_not_a_real_one(value):
    with pytest.raises(InvalidInputError):
        as_finite_vector("v", value, 3)


@pytest.mark.parametrize(
    "text",
    [
        'a = "[[[[[["',
        "a = '{{{{'",
        'a = """\n[[[[\n"""',
        "a = '''\n{{{{\n'''",
        "a = 1 # [[[[[[[",
        'a = "\\"[[["',
        "[[arm]]\nb = [[1, 2], [3, 4]]",
        "t = {x = [1, {y = [2]}]}",
    ],
)
def test_text_depth_counts_only_brackets_outside_strings_and_comments(text):
    data = tomllib.loads(text)

    def depth(value) -> int:
        if isinstance(value, dict):
            return 1 + max((depth(v) for v in value.values()), default=0)
        if isinstance(value, list):
            return 1 + max((depth(v) for v in value), default=0)
        return 0

    # The data's nesting (the root table counted) bounds the brackets written.
    assert text_depth(text)[0] <= depth(data)


@SETTINGS
@given(depth=st.integers(min_value=0, max_value=40), kind=st.sampled_from(["[", "{"]))
def test_nesting_is_read_up_to_the_limit_and_refused_beyond(depth, kind):
    """Arrays or inline tables ``depth`` deep: parsed up to MAX_DEPTH, one error beyond."""
    from flexarm.input_files import field_error
    from flexarm.toml_file import parse_toml

    inner = "1"
    for _ in range(depth):
        inner = f"[{inner}]" if kind == "[" else f"{{a = {inner}}}"
    text = f"v = {inner}\n"
    fail = field_error("config", "t.toml", "a TOML file")
    if depth > MAX_DEPTH:  # brackets written, as the data's containers below the root
        with pytest.raises(InvalidInputError, match="nested"):
            parse_toml(text, fail)
    else:
        assert parse_toml(text, fail) == tomllib.loads(text)


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.booleans(),
    st.text(max_size=4),
    st.complex_numbers(max_magnitude=1e3),
    st.none(),
)


@SETTINGS
@given(
    data=st.recursive(
        NUMBERS,
        lambda c: (
            st.lists(c, max_size=3) | st.dictionaries(st.text("ab", max_size=2), c, max_size=3)
        ),
        max_leaves=12,
    )
)
def test_check_tree_lets_through_only_finite_bounded_numbers(data):
    """Every real number of the data is finite and at most 1e12 after the check, or it raised."""

    def numbers(value):
        if isinstance(value, dict):
            for v in value.values():
                yield from numbers(v)
        elif isinstance(value, list):
            for v in value:
                yield from numbers(v)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            yield value

    try:
        check_tree("", data)
    except InvalidInputError:
        assert any(not math.isfinite(x) or abs(x) > MAX_MAGNITUDE for x in numbers(data))
        return
    assert all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE for x in numbers(data))


@pytest.mark.parametrize("allow_zero", [False, True])
@pytest.mark.parametrize("high", [None, 2.0, 1e15])
def test_check_positive_answers_plain_numbers_as_its_full_check(allow_zero, high):
    """check_positive answers a plain float or int in range directly: for every kind of input
    (in range, zero, signed zero, out of range, NaN, inf, huge ints, bools, NumPy scalars,
    text) the same value, type and sign, or the same error, as the full check."""
    values = [1e-3, 0.0, -0.0, 1, 0, True, False, np.float64(2.0), np.int64(3), 10**400, -1]
    values += [np.nan, np.inf, 1e12, 1e12 * (1 + 1e-15), 10**12, 10**12 + 1, "1", None, -1e-300]
    values += [2.0, 2.0 * (1 + 1e-15), 2, 3, 1e15, 10**15, 10**15 + 1]
    hi = MAX_MAGNITUDE if high is None else high

    def outcome(check, *args):
        try:
            x = check(*args)
        except InvalidInputError as exc:
            return ("error", exc.field, str(exc))
        return ("value", x, type(x), np.copysign(1.0, x))

    for value in values:
        fast = outcome(check_positive, "dt", value, InvalidInputError, allow_zero, high)
        full = outcome(_checked_positive, "dt", value, InvalidInputError, allow_zero, hi)
        assert fast == full, value
