"""The hybrid law compiled in the kernel (control/scenario/compiled_law.py, flexarm/kernel_law.py).

The reference is the Python law on the same kernel plant (``FLEXARM_COMPILED_LAW=0``).

With the SVD's pseudo-inverse (``FLEXARM_LAW_INVERSE=svd``, and always for the
damped law): tolerance none. The compiled law performs each of the Python law's
elementwise IEEE operations in the same order and hands its four products to the
BLAS routines NumPy's ``matmul`` calls, with NumPy's arguments; the sensor solve,
the SVD and the physics are the kernel's on both paths. Every input of every
operation is therefore the same double, so every recorded column must be the same
double: a difference of any size is a bug (and would not stay small: the loop feeds
it back).

With the default least-squares route (Householder QR where J_Dtheta is certified
regular): the same least-squares solution to rounding, a few ulps apart at every
sample. How far that travels through the closed loop is measured, not guessed: the
Python run is repeated with its pseudo-inverse scaled by ``1 ± 4 eps`` and ``1 ± 16
eps``, and the compiled run must stay within four times the largest of those runs'
differences of each column, plus the rounding of the column's own scale (8 eps), as
tests/test_compiled_terms.py does for the compiled terms.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.control.laws.hybrid import SymmetricHybridController
from flexarm.control.scenario import compiled_law as compiled_module
from flexarm.control.scenario.experiment import Experiment
from flexarm.control.scenario.run import run_experiment
from flexarm.control.scenario.run_setup import prepare_run
from flexarm.exceptions import InvalidInputError, SingularityError
from flexarm.kernel import AVAILABLE, SENSOR_ENV, SENSOR_SOLVERS
from flexarm.kernel_law import INVERSE_ENV, LAW_ENV, law_inverse, numpy_blas

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="the compiled kernel is not built")

ARRAYS = ("t", "z", "h", "f_r_solver", "deflections", "report", "closure", "references",
          "command", "theta", "theta_dot", "configurations", "feedforward_torque")  # fmt: skip


@pytest.fixture(scope="module")
def system():
    from flexarm.adam.system import adam_system

    return adam_system()


@pytest.fixture(scope="module")
def blas(system):
    found = numpy_blas(system.fmodel.n_theta)
    if found is None:
        pytest.skip("NumPy's BLAS routines are not found here: the Python law runs")
    return found


def _law(system, name, exp, **kw):
    setup = prepare_run(system, name, exp, None, None)
    if not kw:
        return setup.law
    law = setup.law
    args = (law.servo_gain, law.selection, law.K_zp, law.K_hp, law.control_period)
    return SymmetricHybridController(system, *args, law=name, K_i=law.K_i, **kw)


def _run(monkeypatch, system, name, exp, compiled: bool, law=None):
    """A run with the compiled law or the Python law: (result, samples run compiled)."""
    calls = []
    original = compiled_module.run_compiled

    def spy(plant, ctx, law_c, command, schedule, commands):
        calls.append(1)
        return original(plant, ctx, law_c, command, schedule, commands)

    monkeypatch.setattr(compiled_module, "run_compiled", spy)
    monkeypatch.setenv(LAW_ENV, "1" if compiled else "0")
    result = run_experiment(system, name, exp, kernel="compiled", controller=law)
    return result, len(calls)


@pytest.mark.parametrize("sensors", SENSOR_SOLVERS)
@pytest.mark.parametrize("name", ["paper", "integral"])
def test_section6_with_the_svd_inverse_bit_for_bit(monkeypatch, system, blas, name, sensors):
    monkeypatch.setenv(SENSOR_ENV, sensors)  # the same sensor solve on both paths
    monkeypatch.setenv(INVERSE_ENV, "svd")
    exp = Experiment()
    law_c, law_p = _law(system, name, exp), _law(system, name, exp)
    compiled, n_compiled = _run(monkeypatch, system, name, exp, True, law_c)
    python, n_python = _run(monkeypatch, system, name, exp, False, law_p)
    assert (n_compiled, n_python) == (1, 0)  # the compiled loop ran, and only there
    for field in ARRAYS:
        a, b = getattr(compiled, field), getattr(python, field)
        if a is None or b is None:
            assert a is b, field
        else:
            np.testing.assert_array_equal(a, b, err_msg=field)
    # the integral state is handed back to the law: xi after the run, bit for bit
    np.testing.assert_array_equal(law_c.integral_state, law_p.integral_state)
    if name == "integral":
        assert np.any(law_c.integral_state != 0.0)


EPS = np.finfo(float).eps


def _perturbed_python_runs(monkeypatch, system, name, exp) -> list:
    """Python runs with the law's pseudo-inverse scaled by 1 +- 4 eps and 1 +- 16 eps."""
    original = SymmetricHybridController._pinv
    runs = []
    for factor in (1 + 4 * EPS, 1 - 4 * EPS, 1 + 16 * EPS, 1 - 16 * EPS):
        with monkeypatch.context() as m:
            m.setattr(
                SymmetricHybridController,
                "_pinv",
                lambda self, J, svd=None, f=factor: original(self, J, svd) * f,
            )
            runs.append(_run(m, system, name, exp, False)[0])
    return runs


@pytest.mark.parametrize("name", ["paper", "integral"])
def test_section6_least_squares_to_rounding(monkeypatch, system, blas, name):
    exp = Experiment()
    compiled, n_compiled = _run(monkeypatch, system, name, exp, True)
    python, _ = _run(monkeypatch, system, name, exp, False)
    monkeypatch.setenv(INVERSE_ENV, "svd")
    by_svd, _ = _run(monkeypatch, system, name, exp, True)
    monkeypatch.delenv(INVERSE_ENV)
    assert n_compiled == 1
    # the route was taken: the QR run is not the SVD route's bits (which are Python's)
    assert not np.array_equal(compiled.report, by_svd.report)
    perturbed = _perturbed_python_runs(monkeypatch, system, name, exp)
    for field in ARRAYS:
        a, b = getattr(compiled, field), getattr(python, field)
        if a is None or b is None:
            assert a is b, field
            continue
        a, b = np.asarray(a, float), np.asarray(b, float)
        spread = max(np.abs(np.asarray(getattr(r, field), float) - b).max() for r in perturbed)
        reach = 4 * spread + 8 * EPS * max(np.abs(b).max(), 1.0)
        assert np.abs(a - b).max() <= reach, field


def test_the_inverse_is_checked(monkeypatch):
    monkeypatch.setenv(INVERSE_ENV, "lu")
    with pytest.raises(InvalidInputError, match=INVERSE_ENV):
        law_inverse()
    monkeypatch.setenv(INVERSE_ENV, " SVD ")
    assert law_inverse() == "svd"
    monkeypatch.delenv(INVERSE_ENV)
    assert law_inverse() == "qr"


def test_damped_inverse_bit_for_bit(monkeypatch, system, blas):
    exp = Experiment(duration=0.6)
    law_c = _law(system, "integral", exp, damping=0.05)
    law_p = _law(system, "integral", exp, damping=0.05)
    compiled, n = _run(monkeypatch, system, "integral", exp, True, law_c)
    python, _ = _run(monkeypatch, system, "integral", exp, False, law_p)
    assert n == 1
    np.testing.assert_array_equal(compiled.report, python.report)
    np.testing.assert_array_equal(compiled.command, python.command)


def test_singular_raises_as_python(monkeypatch, system, blas):
    # a threshold above every conditioning of J_Dtheta: singular at sample 0 on both paths
    exp = Experiment(duration=0.3)
    messages = []
    for compiled in (True, False):
        law = _law(system, "paper", exp, singular_threshold=0.999)
        with pytest.raises(SingularityError) as info:
            _run(monkeypatch, system, "paper", exp, compiled, law)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_terms_and_switch_keep_python(monkeypatch, system, blas):
    exp = Experiment(duration=0.3, inertia_feedforward=True)
    _, n = _run(monkeypatch, system, "paper", exp, True, _law(system, "paper", exp))
    assert n == 0  # a term the kernel does not run (inertia feed-forward): the Python law

    class Custom(SymmetricHybridController):
        pass

    law = _law(system, "paper", Experiment(duration=0.3))
    custom = Custom.__new__(Custom)
    custom.__dict__.update(law.__dict__)
    _, n = _run(monkeypatch, system, "paper", Experiment(duration=0.3), True, custom)
    assert n == 0  # a subclass may change the law: the Python law
    _, n = _run(monkeypatch, system, "paper", Experiment(duration=0.3), False)
    assert n == 0  # FLEXARM_COMPILED_LAW=0


def test_numpy_blas_matches_numpy(system, blas):
    # numpy_blas checks itself; here against products of another seed and shape
    import ctypes

    gemm = ctypes.CFUNCTYPE(
        None, *([ctypes.c_int] * 3), *([ctypes.c_int64] * 3), ctypes.c_double,
        *([ctypes.c_void_p, ctypes.c_int64] * 2), ctypes.c_double, ctypes.c_void_p,
        ctypes.c_int64,
    )(blas.gemm)  # fmt: skip
    rng = np.random.default_rng(7)
    A, B = rng.standard_normal((5, 4)), rng.standard_normal((4, 9))
    C = np.zeros((5, 9))
    gemm(101, 111, 111, 5, 9, 4, 1.0, A.ctypes.data, 4, B.ctypes.data, 9, 0.0, C.ctypes.data, 9)
    np.testing.assert_array_equal(C, A @ B)


def test_progress_chunks_bit_for_bit(monkeypatch, system, blas):
    # with a progress bar the samples run in chunks of PROGRESS_CHUNK: the same run
    exp = Experiment(duration=0.9)  # 61 samples: three chunks
    monkeypatch.setenv(LAW_ENV, "1")
    whole = run_experiment(system, "integral", exp, kernel="compiled")
    chunked = run_experiment(system, "integral", exp, kernel="compiled", progress=True)
    assert whole.t.size > 2 * compiled_module.PROGRESS_CHUNK
    np.testing.assert_array_equal(whole.report, chunked.report)
    np.testing.assert_array_equal(whole.command, chunked.command)
