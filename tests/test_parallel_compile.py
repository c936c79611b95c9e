"""The kernel's units compiled in parallel, longest first, and the install told (kernel/parallel_compile.py).

Imported by path, as ``setup.py`` does. The schedule is checked against a
brute force over every assignment of units to cores; the compile function
against a stand-in compiler that records the order and the overlap of its
units.
"""

from __future__ import annotations

import importlib.util
import itertools
import sys
import threading
import time
from pathlib import Path

import pytest

KERNEL = Path(__file__).resolve().parents[1] / "kernel"


@pytest.fixture(scope="module")
def pc():
    spec = importlib.util.spec_from_file_location(
        "parallel_compile", KERNEL / "parallel_compile.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_kernel_unit_has_a_measured_time(pc):
    sys.path.insert(0, str(KERNEL))
    try:
        from kernel_extension import SOURCES
    finally:
        sys.path.remove(str(KERNEL))
    # No stale name in the table (a unit not in it counts as the measured ones' mean).
    assert set(pc.UNIT_SECONDS) <= set(SOURCES)


@pytest.mark.parametrize("jobs", [1, 2, 3])
def test_longest_first_is_within_the_bound_of_the_best_schedule(pc, jobs):
    # the best schedule by exhaustive search (jobs ** units assignments): the ten longest
    # units keep it at 59049 cases; the rule and its bound do not depend on the count
    units = sorted(pc.UNIT_SECONDS, key=pc.UNIT_SECONDS.get, reverse=True)[:10]
    costs = [pc.UNIT_SECONDS[u] for u in units]
    best = min(
        max(sum(c for c, a in zip(costs, assign, strict=True) if a == k) for k in range(jobs))
        for assign in itertools.product(range(jobs), repeat=len(costs))
    )
    lpt = pc.estimate_seconds(units, jobs)
    assert best <= lpt <= (4 / 3 - 1 / (3 * jobs)) * best + 1e-9  # Graham's bound of the rule
    # one core: the sum, added longest first (its rounding: a few ulps of the total)
    assert pc.estimate_seconds(units, 1) == pytest.approx(sum(costs), rel=len(costs) * 1e-16)


def test_the_jobs_follow_the_environment(pc, monkeypatch):
    monkeypatch.delenv("FLEXARM_BUILD_JOBS", raising=False)
    monkeypatch.delenv("NPY_NUM_BUILD_JOBS", raising=False)
    assert pc.build_jobs() == pc.cores()
    monkeypatch.setenv("NPY_NUM_BUILD_JOBS", "3")
    assert pc.build_jobs() == 3
    monkeypatch.setenv("FLEXARM_BUILD_JOBS", "1")
    assert pc.build_jobs() == 1
    monkeypatch.setenv("FLEXARM_BUILD_JOBS", "zero")
    assert pc.build_jobs() == 3


def test_say_writes_the_log_line(pc, capsys):
    pc.say("hello")  # and the terminal when there is one; none here is fine
    assert capsys.readouterr().out == "flexarm: hello\n"


def test_the_announcement_says_units_cores_and_time(pc):
    text = pc.announcement(list(pc.UNIT_SECONDS), 2, load=0.0)
    assert f"{len(pc.UNIT_SECONDS)} units, 2 at a time" in text
    assert f"on {pc.cores()} core(s)" in text
    assert "reuses it" in text


class _Compiler:
    """A stand-in for setuptools' compiler: each unit sleeps its cost / 200 and is recorded."""

    def __init__(self, costs):
        self.costs = costs
        self.started, self.running, self.most = [], 0, 0
        self.lock = threading.Lock()

    def _setup_compile(self, output_dir, macros, include_dirs, sources, depends, extra_postargs):
        build = {f"{s}.o": (s, ".cpp") for s in sources}
        return macros, list(build), extra_postargs, [], build

    def _get_cc_args(self, pp_opts, debug, extra_preargs):
        return []

    def _compile(self, obj, src, ext, cc_args, extra_postargs, pp_opts):
        with self.lock:
            self.started.append(src)
            self.running += 1
            self.most = max(self.most, self.running)
        time.sleep(self.costs[src] / 2000.0)
        with self.lock:
            self.running -= 1


def test_the_compile_function_starts_the_longest_and_runs_them_at_once(pc, monkeypatch, capsys):
    import setuptools  # noqa: F401, I001  (first: its distutils, the one install() patches)
    from distutils import ccompiler

    monkeypatch.setenv("FLEXARM_BUILD_JOBS", "2")
    saved = ccompiler.CCompiler.compile
    try:
        pc.install()
        compile_units = ccompiler.CCompiler.compile
    finally:
        ccompiler.CCompiler.compile = saved
    sources = sorted(pc.UNIT_SECONDS)  # setuptools' order: by name
    fake = _Compiler(pc.UNIT_SECONDS)
    objects = compile_units(fake, sources)
    assert objects == [f"{s}.o" for s in sources]
    longest = sorted(pc.UNIT_SECONDS, key=pc.UNIT_SECONDS.get, reverse=True)
    assert fake.started[:2] == longest[:2]
    assert fake.most == 2
    out = capsys.readouterr().out
    assert out.count("flexarm: compiled ") == len(sources) and "compiling the C++ kernel" in out
