"""The QP law compiled in the kernel (flexarm/kernel_qp_law.py, control/scenario/compiled_qp.py).

The reference is the Python QP law on the same kernel plant (``FLEXARM_COMPILED_LAW=0``).

**Tolerance, derived from what differs.** Both laws solve the same box QP each sample,
but ProxSuite stops each solve once its residual is below ``eps_abs``: its answer is
any point within the law's own accuracy bound of the exact minimiser, and the
compiled law (Eigen's products and SVDs, a warm start from a slightly different
previous solution) stops at another such point than the Python law. A run is
therefore defined only to within how much the CSV moves when ProxSuite's stopping
point moves within its tolerance. That is measured here on the reference itself:
the Python law with ``eps_abs`` and with ``eps_abs / 10`` (a run nearer the exact QP
solutions; ProxSuite still reaches ``1e-11`` on every sample, checked, where ``1e-12``
fails and its fallback changes the run), per CSV column, :math:`\\delta`. The compiled run and the Python run each
lie within about :math:`\\delta` of the exact-QP run, so by the triangle inequality
they may differ by :math:`2\\delta`; on top, rounding (the look-ahead's Cholesky,
the SVDs) of :data:`ROUNDING` times each column's scale. Both are taken per column
over the whole run. A compiled law that differed in any real way (a missing term,
a bound off, the look-ahead's window one node off) moves the columns by orders of
magnitude more (checked: :func:`test_tolerance_sees_a_wrong_law`). Measured, the
compiled run uses at most 59 % of the tolerance (a tip deflection of ``panda_limits``).

The log's active bounds (count per sample) must agree except where the reference
itself is not decided: samples at which the two Python runs (``eps_abs`` and
``eps_abs / 10``) already disagree.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexarm.control.config.pair import build_pair
from flexarm.control.config.qp_table import qp_factory
from flexarm.control.laws.qp_law import QPHybridController
from flexarm.control.laws.terms import Term
from flexarm.control.outputs.run_files import run_columns, run_table
from flexarm.control.scenario.compiled_qp import qp_setup
from flexarm.control.scenario.run import run_experiment
from flexarm.exceptions import InvalidInputError
from flexarm.kernel import AVAILABLE
from flexarm.kernel_law import LAW_ENV
from flexarm.kernel_path import _ext
from flexarm.kernel_qp_law import compiled_qp_law

pytestmark = pytest.mark.skipif(
    not AVAILABLE or not hasattr(_ext, "QPLaw"), reason="the compiled kernel is not built"
)

REPO = Path(__file__).resolve().parents[1]
#: Every shipped example whose law is the QP law.
QP_EXAMPLES = ("panda_limits", "panda_limits_fast")
#: Relative rounding allowance per column [-]: a few thousand roundings of 2.2e-16
#: through the loop (the hybrid law's kernel-against-Python comparison, docs/kernel.md).
ROUNDING = 1e-9
#: How much tighter the reference's near-exact run solves its QPs [-].
TIGHTER = 10.0


def _run(monkeypatch, pair, compiled: bool, **options):
    """A run of the example's law: ``(result, law)``."""
    cfg = pair.config
    opts = {**dict(cfg.qp_options or {}), **options}
    factory, laws = qp_factory(opts), []

    def make(*args):
        laws.append(factory(*args))
        return laws[-1]

    monkeypatch.setenv(LAW_ENV, "1" if compiled else "0")
    result = run_experiment(pair.system, cfg.law, cfg.experiment, servo=pair.servo, controller=make)
    return result, laws[-1]


@pytest.fixture(scope="module", params=QP_EXAMPLES)
def runs(request):
    mp = pytest.MonkeyPatch()
    pair = build_pair(REPO / "examples" / f"{request.param}.toml")
    eps = QPHybridController.__init__.__kwdefaults__["eps_abs"]
    out = {
        "pair": pair,
        "compiled": _run(mp, pair, True),
        "python": _run(mp, pair, False),
        "tight": _run(mp, pair, False, eps_abs=eps / TIGHTER),
    }
    mp.undo()
    return out


def _tolerance(runs) -> np.ndarray:
    """Per CSV column: 2 delta + ROUNDING * scale (module docstring)."""
    system = runs["pair"].system
    ref = run_table(system, runs["python"][0])
    assert runs["tight"][1].log()["qp_solved"].all()  # else delta is not the stopping point's
    tight = run_table(system, runs["tight"][0])
    delta = np.max(np.abs(ref - tight), axis=0)
    return 2.0 * delta + ROUNDING * np.max(np.abs(ref), axis=0)


def test_compiled_run_taken(runs):
    assert runs["compiled"][1].compiled_run is not None  # the kernel ran the law
    assert runs["compiled"][1].compiled_run.samples == runs["compiled"][0].t.size
    assert getattr(runs["python"][1], "compiled_run", None) is None


def test_every_csv_column_to_tolerance(runs):
    system = runs["pair"].system
    names = run_columns(system, runs["python"][0])
    a = run_table(system, runs["compiled"][0])
    b = run_table(system, runs["python"][0])
    assert a.shape == b.shape
    tol = _tolerance(runs)
    worst = np.max(np.abs(a - b), axis=0)
    bad = [(n, w, t) for n, w, t in zip(names, worst, tol, strict=True) if not w <= t]
    assert not bad, bad


def test_log_to_tolerance(runs):
    la, lb, lt = runs["compiled"][1].log(), runs["python"][1].log(), runs["tight"][1].log()
    assert set(la) == set(lb)
    for name in la:
        assert la[name].shape == lb[name].shape, name
    # active bounds: equal wherever the reference is decided (module docstring)
    decided = lb["active_bounds"] == lt["active_bounds"]
    np.testing.assert_array_equal(la["active_bounds"][decided], lb["active_bounds"][decided])
    assert decided.mean() > 0.9  # the comparison covers the run
    # the plan rate (re-timing) and the pose error: to the CSV's own tolerance
    for name in ("plan_rate", "pose_error"):
        d = np.abs(lb[name] - lt[name]).max()
        scale = np.abs(lb[name]).max()
        assert np.abs(la[name] - lb[name]).max() <= 2 * d + ROUNDING * scale, name


def test_state_handed_back(runs):
    rest_c, rest_p = runs["compiled"][0].rest, runs["python"][0].rest
    assert rest_c.periods == rest_p.periods > 0  # the rest start settled in the kernel
    law_c, law_p = runs["compiled"][1], runs["python"][1]
    xi_c, xi_p = law_c.integral_state, law_p.integral_state
    scale = np.abs(xi_p).max()
    assert scale > 0
    assert np.abs(xi_c - xi_p).max() <= 1e-6 * scale  # integrated over the run: loose
    if law_p.retimer is not None:
        assert law_c.retimer.tau == pytest.approx(law_p.retimer.tau, rel=1e-9)


def test_tolerance_sees_a_wrong_law(monkeypatch, runs):
    # the same run with the compiled law and a position gain 1 % off: far outside (the
    # law's tolerance is a stopping point's, not a parameter's)
    pair = runs["pair"]
    gain = dict(pair.config.qp_options or {}).get("position_gain", 0.1)
    wrong, _ = _run(monkeypatch, pair, True, position_gain=gain * 1.01)
    system = pair.system
    d = np.abs(run_table(system, wrong) - run_table(system, runs["python"][0])).max(axis=0)
    assert np.any(d > 10 * _tolerance(runs))


class _UserTerm(Term):
    kinds = ("feedforward_torque",)

    def feedforward_torque(self, step):
        return None


def test_what_it_does_not_know_keeps_python(monkeypatch):
    pair = build_pair(REPO / "examples" / "panda_limits_fast.toml")
    cfg = pair.config

    class Sub(QPHybridController):
        pass

    def sub(system, gain, exp, law):
        return Sub.from_experiment(system, gain, exp, law)

    def user_term(system, gain, exp, law):
        return exp.controller(system, gain, law, cls=QPHybridController, extra_terms=[_UserTerm()])

    monkeypatch.setenv(LAW_ENV, "1")
    for factory in (sub, user_term):
        laws = []

        def make(*args, factory=factory, laws=laws):
            laws.append(factory(*args))
            return laws[-1]

        exp = dataclasses.replace(cfg.experiment, duration=0.05)
        run_experiment(pair.system, cfg.law, exp, servo=pair.servo, controller=make)
        assert getattr(laws[-1], "compiled_run", None) is None


def test_bad_setup_names_its_field(monkeypatch):
    monkeypatch.setenv(LAW_ENV, "1")
    with pytest.raises(InvalidInputError, match="qp_law setup"):
        compiled_qp_law({"rate_gain": np.zeros(12)}, 14)
    assert qp_setup is not None


def test_progress_chunks_and_rest_bit_for_bit(monkeypatch):
    # with a progress bar the samples run in chunks: the same C++ state, the same run
    from flexarm.control.scenario import compiled_qp

    pair = build_pair(REPO / "examples" / "panda_limits_fast.toml")
    cfg = pair.config
    exp = dataclasses.replace(cfg.experiment, duration=0.6)  # 61 samples: three chunks
    monkeypatch.setenv(LAW_ENV, "1")
    factory = qp_factory(dict(cfg.qp_options or {}))
    runs = [
        run_experiment(pair.system, cfg.law, exp, servo=pair.servo, controller=factory, progress=p)
        for p in (False, True)
    ]
    assert runs[0].t.size > 2 * compiled_qp.PROGRESS_CHUNK
    assert runs[0].rest == runs[1].rest and runs[0].rest.periods > 0  # settled in the kernel
    for field in ("report", "command", "feedforward_torque", "configurations"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field))


def test_singular_raises_as_python(monkeypatch):
    # a threshold above every conditioning of J_Dtheta: singular at sample 0 on both paths
    from flexarm.adam.system import adam_system
    from flexarm.control.scenario.experiment import Experiment
    from flexarm.exceptions import SingularityError

    system, exp = adam_system(), Experiment(duration=0.1, rest_start=False)

    def factory(system, gain, exp, law):
        return QPHybridController.from_experiment(system, gain, exp, law, singular_threshold=0.999)

    from flexarm.control.scenario import compiled_qp

    made = []
    real = compiled_qp.compiled_qp_law
    monkeypatch.setattr(
        compiled_qp, "compiled_qp_law", lambda *a: made.append(real(*a)) or made[-1]
    )
    messages = []
    for compiled in (True, False):
        monkeypatch.setenv(LAW_ENV, "1" if compiled else "0")
        with pytest.raises(SingularityError) as info:
            run_experiment(system, "paper", exp, controller=factory)
        messages.append(str(info.value))
    assert made[0] is not None and made[1] is None  # the kernel raised the first
    assert messages[0] == messages[1]
