"""Property-based tests of the input boundary (hypothesis).

Whatever the input (wrong types, NaN/inf, huge and tiny numbers, strings,
non-UTF-8 bytes), a public entry point either works or raises a
:class:`~flexarm.exceptions.FlexarmError`; the CLI ends with exit status 0 or
2 and never a traceback. Each property draws a bounded number of examples
(``max_examples`` below, 590 in all; ``FLEXARM_HYPOTHESIS_SCALE=8`` draws 8x) with no deadline (the machine is
shared), and the derandomized database-free profile keeps runs reproducible.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexarm.exceptions import FlexarmError, FlexarmWarning

#: ``FLEXARM_HYPOTHESIS_SCALE=10`` draws ten times the examples (a deeper search by hand).
SCALE = float(os.environ.get("FLEXARM_HYPOTHESIS_SCALE", "1"))
SETTINGS = settings(  # the rest: conftest's profile
    max_examples=int(60 * SCALE),
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: Numbers of every kind: NaN, inf, huge, tiny, negative zero, integers, booleans.
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 5e-324, 1.7976931348623157e308]),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.booleans(),
)
#: Anything a user might put in a field.
ANYTHING = st.one_of(
    NUMBERS,
    st.none(),
    st.text(max_size=8),
    st.binary(max_size=8),
    st.complex_numbers(allow_nan=True, allow_infinity=True),
    st.lists(NUMBERS, max_size=4),
    st.dictionaries(st.text(max_size=3), NUMBERS, max_size=2),
)


def works_or_flexarm_error(call):
    """Run ``call``; any exception that is not a FlexarmError fails the property."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlexarmWarning)
        try:
            return call()
        except FlexarmError:
            return None


# ----------------------------------------------------------------- validation
@SETTINGS
@given(value=ANYTHING)
def test_scalar_checks(value):
    from flexarm.input_checks import check_integer, check_positive, check_real

    for check in (check_real, check_positive, check_integer):
        out = works_or_flexarm_error(lambda c=check: c("x", value))
        if out is not None:
            assert (math.isfinite(out) and abs(out) <= 1e12) or check is check_integer


@SETTINGS
@given(value=st.one_of(ANYTHING, st.lists(st.lists(NUMBERS, max_size=3), max_size=3)))
def test_vector_check(value):
    from flexarm.input_checks import as_finite_vector

    out = works_or_flexarm_error(lambda: as_finite_vector("q", value, 3))
    if out is not None:
        assert out.shape == (3,) and out.dtype == float and np.all(np.abs(out) <= 1e12)


# ----------------------------------------------------------------- specs
SPEC_FIELDS = ("link", "length", "EI", "EI_y", "GJ", "mass", "damping_ratio", "model", "segments")
SPEC_VALUES = st.one_of(ANYTHING, st.sampled_from(["link3", "paper", "precise", "beam2"]))


@settings(SETTINGS, max_examples=int(80 * SCALE))
@given(changes=st.dictionaries(st.sampled_from(SPEC_FIELDS), SPEC_VALUES, max_size=4))
def test_spec_tables(changes):
    from flexarm.spec import specs_from_dicts

    entry = {"link": "link3", "length": 0.359, "EI": 288.1, "diameter": 0.013, **changes}
    if "EI_y" in entry and "EI" in entry:
        del entry["EI"]
    specs = works_or_flexarm_error(lambda: specs_from_dicts([entry], source="link"))
    if specs:
        (s,) = specs
        assert all(math.isfinite(k) and 0 < k <= 1e12 for k in s.stiffness)


# ----------------------------------------------------------------- Experiment
EXPERIMENT_FIELDS = (
    "K_zp", "K_hp", "K_i", "control_period", "physics_step", "duration", "motion_distance",
    "motion_duration", "internal_force", "internal_moment", "baumgarte_beta", "selection",
    "motion_direction", "gravity_compensation", "posture_gain", "foo",
)  # fmt: skip


@SETTINGS
@given(fields=st.dictionaries(st.sampled_from(EXPERIMENT_FIELDS), ANYTHING, max_size=3))
def test_experiment_fields(fields):
    from flexarm.control import Experiment

    exp = works_or_flexarm_error(lambda: Experiment(**fields))
    if exp is not None:
        works_or_flexarm_error(exp.internal_wrench)
        works_or_flexarm_error(exp.steps_per_sample)
        for f in dataclasses.fields(exp):
            value = getattr(exp, f.name)
            if isinstance(value, float):
                assert math.isfinite(value)


# ----------------------------------------------------------------- grid strings
@SETTINGS
@given(
    text=st.one_of(
        st.text(max_size=30),
        st.builds(
            lambda n, a: f"{n}={a}",
            st.sampled_from(["K_hp", "duration", "K_zp", "object_mass", "nope"]),
            st.text(alphabet="0123456789.,:-einfa ", max_size=20),
        ),
    )
)
def test_grid_strings(text):
    from flexarm.control.sweep.grid import MAX_GRID_POINTS, SweepGrid

    grid = works_or_flexarm_error(lambda: SweepGrid.from_args([text]))
    if grid is not None:
        assert 1 <= len(grid.points()) <= MAX_GRID_POINTS
        assert all(math.isfinite(v) for a in grid.axes for v in a.values)


# ----------------------------------------------------------------- configuration tables
TASK_KEYS = ("duration", "K_hp", "internal_force", "baumgarte_beta", "motion_duration", "law")


@pytest.fixture(scope="module")
def adam_config():
    from flexarm.control.config.tables import PACKAGE_PREFIX  # noqa: F401  (flexarm: paths)

    try:
        import tomllib
    except ModuleNotFoundError:  # pragma: no cover
        import tomli as tomllib
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "adam_pair.toml"
    return tomllib.loads(path.read_text()), path.parent


@settings(SETTINGS, max_examples=int(40 * SCALE))
@given(
    key=st.sampled_from(TASK_KEYS),
    value=st.one_of(ANYTHING, st.text(alphabet="\udcff\x00ab", max_size=3)),
)
def test_configuration_tables(adam_config, key, value):
    import copy

    from flexarm.control.config.loader import parse_config

    data, base = adam_config
    data = copy.deepcopy(data)
    data["task"][key] = value
    cfg = works_or_flexarm_error(lambda: parse_config(data, base))
    if cfg is not None:
        assert math.isfinite(cfg.experiment.duration)


@settings(SETTINGS, max_examples=int(30 * SCALE))
@given(blob=st.binary(max_size=64))
def test_configuration_bytes(tmp_path_factory, blob):
    from flexarm.control.config.loader import load_config
    from flexarm.spec import load_specs

    path = tmp_path_factory.mktemp("bytes") / "c.toml"
    path.write_bytes(blob)
    works_or_flexarm_error(lambda: load_config(path))
    works_or_flexarm_error(lambda: load_specs(path))


# ----------------------------------------------------------------- state vectors and torques
@pytest.fixture(scope="module")
def pair():
    from flexarm.adam.system import adam_system

    return adam_system()


@settings(SETTINGS, max_examples=int(40 * SCALE))
@given(data=st.data())
def test_state_vectors(pair, data):
    from flexarm.state import SystemState

    nq, nv = pair.nq, pair.nv
    q = data.draw(
        st.one_of(
            ANYTHING,
            st.lists(NUMBERS, min_size=nq, max_size=nq),
            st.just(pair.q0 * 1e300),
            st.just(np.stack([pair.q0, pair.q0])),
        )
    )
    v = data.draw(st.one_of(st.none(), ANYTHING, st.lists(NUMBERS, min_size=nv, max_size=nv)))
    with np.errstate(all="ignore"):
        works_or_flexarm_error(lambda: SystemState(pair, q, v))


@settings(SETTINGS, max_examples=int(40 * SCALE))
@given(tau=st.one_of(ANYTHING, st.lists(NUMBERS, min_size=6, max_size=6)))
def test_torques(pair, tau):
    from flexarm.integrator import SemiImplicitEuler
    from flexarm.state import SystemState

    state = SystemState(pair)
    with np.errstate(all="ignore"):
        works_or_flexarm_error(lambda: SemiImplicitEuler(pair, 1e-3).step(state, tau=tau))


# ----------------------------------------------------------------- the CLI
CLI_WORDS = [
    "--grid", "K_hp=1", "--workers", "0", "--segments", "-1", "--model", "precise",
    "--out", "/proc/x", "--law", "paper", "--time-limit", "nan", "K_hp=0:1:1e9",
]  # fmt: skip
ARGS = st.lists(st.one_of(st.sampled_from(CLI_WORDS), st.text(max_size=6)), max_size=6)


@settings(SETTINGS, max_examples=int(60 * SCALE))
@given(args=ARGS)
def test_cli_exit_status(tmp_path_factory, capsys, args):
    """``flexarm sweep`` with any arguments: status 0 or 2, never a traceback.

    ``--workers 0`` comes last, so a grid that happens to be valid stops
    before any cluster starts (or argparse refuses the combination).
    """
    from flexarm.cli import main

    out = str(tmp_path_factory.mktemp("cli"))
    argv = ["sweep", "--out", out, *args, "--workers", "0"]
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse: usage error
        status = exc.code
    err = capsys.readouterr().err
    assert status in (0, 2), (argv, err)
    assert "Traceback" not in err, argv


# ----------------------------------------------------------------- loaded URDF attributes
@pytest.fixture(scope="module")
def flex_urdf():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "urdf" / "adam_arm_flex.urdf").read_text()
    skip = ("name", "link", "joint", "version", "filename", "joints")
    attrs = [m.span(2) for m in re.finditer(r'(\w+)="([^"]*)"', text) if m.group(1) not in skip]
    return text, attrs


@settings(SETTINGS, max_examples=int(60 * SCALE))
@given(
    data=st.data(),
    value=st.one_of(
        st.sampled_from(["nan", "inf", "-1", "abc", "", "1e300", "0", "1 2", "-1e-9", " 1"]),
        st.text(alphabet="0123456789.-e ", max_size=6),
    ),
)
def test_loaded_urdf_attributes(flex_urdf, capfd, data, value):
    """One attribute of the flexible ADAM URDF replaced: loads or URDFError, urdfdom silent."""
    from flexarm.model import FlexibleModel

    text, attrs = flex_urdf
    start, end = data.draw(st.sampled_from(attrs))
    works_or_flexarm_error(lambda: FlexibleModel.from_urdf(text[:start] + value + text[end:]))
    assert "urdf_parser" not in capfd.readouterr().err  # urdfdom printed nothing of its own
