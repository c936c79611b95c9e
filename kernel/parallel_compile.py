"""The kernel's translation units compiled in parallel, longest first, and the install told so.

Used by ``setup.py`` (and its messages by ``kernel/flexarm_build_backend.py``);
plain Python, no dependency beyond the standard library and setuptools.

**Why longest first.** setuptools hands the units to the compiler sorted by
name (``bindings``, ``control``, ``kkt``, ``model_io``, ``step``), and
pybind11's ``ParallelCompile`` (which did run two at once in pip's isolated
build: measured, two ``cc1plus`` processes from 40 s to 430 s of a 650 s
install at load 8) starts them in that order, so the longest, ``step.cpp``
(94 CPU seconds), started last and ran alone for its last 210 s: most of the
compile's tail was one unit on one core. :func:`install` replaces it with a
pool of :func:`build_jobs` threads that starts the units in decreasing
:data:`UNIT_SECONDS` (the longest-processing-time rule): on two idle cores
the measured units take 120 s instead of 152 s, 116 s being the bound.

**What the install says.** pip shows a build backend's output only with
``-v`` or when it fails, so :func:`say` writes each line to standard output
(the ``-v`` log, CI, ``.ci/run``'s ``grep``) *and* to the terminal
``/dev/tty`` when there is one (pip runs the backend in the same session: a
user typing ``pip install -e .`` sees the lines between pip's own); without a
terminal (CI, a pipe) only the first. Before the first unit it says what it
compiles, on how many cores and for about how long; after each unit, which
one and how long it took.
"""

from __future__ import annotations

import os
import time
from multiprocessing.pool import ThreadPool

__all__ = [
    "UNIT_SECONDS",
    "announcement",
    "build_jobs",
    "cores",
    "estimate_seconds",
    "install",
    "say",
]

#: CPU seconds of each unit, g++ 12 -O3, measured one at a time on the 2-core
#: development machine (user time, so independent of its load): the order and
#: the estimate; a unit not listed counts as their mean.
UNIT_SECONDS = {
    "kernel/src/sensors.cpp": 88.57,
    "kernel/src/law_kinematics.cpp": 87.1,
    "kernel/src/step.cpp": 66.24,
    "kernel/src/tree.cpp": 64.38,
    "kernel/src/kkt.cpp": 60.24,
    "kernel/src/box_qp.cpp": 36.82,
    "kernel/src/model_io.cpp": 35.24,
    "kernel/bindings.cpp": 23.05,
    "kernel/src/control.cpp": 19.67,
    "kernel/src/law_terms.cpp": 17.72,
    "kernel/src/lookahead.cpp": 16.69,
    "kernel/src/schur.cpp": 14.75,
    "kernel/src/qp_law.cpp": 12.29,
    "kernel/src/hybrid_law.cpp": 6.71,
    "kernel/src/qp_run.cpp": 2.97,
    "kernel/src/hybrid_terms.cpp": 2.35,
}
#: Environment variables that set the number of parallel units (first found wins).
JOBS_ENV = ("FLEXARM_BUILD_JOBS", "NPY_NUM_BUILD_JOBS")


def say(text: str) -> None:
    """``flexarm: text`` on standard output and, when there is one, on the terminal."""
    line = f"flexarm: {text}"
    print(line, flush=True)
    try:
        with open("/dev/tty", "w") as tty:  # pip hides the backend's output, not the terminal
            tty.write(f"\r{line}\n")
    except OSError:  # no terminal (CI, a pipe): standard output only
        pass


def cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def build_jobs() -> int:
    """Units compiled at once: ``FLEXARM_BUILD_JOBS`` / ``NPY_NUM_BUILD_JOBS``, else the cores."""
    for name in JOBS_ENV:
        value = os.environ.get(name, "").strip()
        if value.isdigit() and int(value) > 0:
            return int(value)
    return cores()


def _cost(source: str) -> float:
    key = source.replace(os.sep, "/")
    key = key[key.find("kernel/") :] if "kernel/" in key else key
    return UNIT_SECONDS.get(key, sum(UNIT_SECONDS.values()) / len(UNIT_SECONDS))


def estimate_seconds(sources, jobs: int) -> float:
    """Wall time of the units on ``jobs`` free cores, longest first [s] (the makespan)."""
    ends = [0.0] * max(1, jobs)
    for cost in sorted((_cost(s) for s in sources), reverse=True):
        ends[ends.index(min(ends))] += cost
    return max(ends)


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


def announcement(sources, jobs: int, load: float | None = None) -> str:
    """What the compile will do: units, cores, and its time idle and at the current load."""
    n = cores()
    idle = estimate_seconds(sources, min(jobs, n))
    if load is None:
        try:
            load = os.getloadavg()[0]
        except OSError:  # pragma: no cover
            load = 0.0
    busy = idle * max(1.0, (load + min(jobs, n)) / n)  # the cores shared with the load
    return (
        f"compiling the C++ kernel (flexarm._kernel): {len(sources)} units, {jobs} at a time on "
        f"{n} core(s); about {_minutes(idle)} on idle cores, about {_minutes(busy)} at the "
        f"current load {load:.1f} (unit times measured on a 2-core machine); done once: the "
        "next install reuses it (docs/install.md)"
    )


def install() -> None:
    """Make setuptools' compiler compile a build's units in parallel, longest first, with messages."""
    # isort: off
    import setuptools  # noqa: F401  (first: the distutils that build_ext uses is setuptools')
    from distutils import ccompiler

    # isort: on

    def compile_units(
        compiler,
        sources,
        output_dir=None,
        macros=None,
        include_dirs=None,
        debug=False,
        extra_preargs=None,
        extra_postargs=None,
        depends=None,
    ):
        macros, objects, extra_postargs, pp_opts, build = compiler._setup_compile(
            output_dir, macros, include_dirs, sources, depends, extra_postargs
        )
        cc_args = compiler._get_cc_args(pp_opts, debug, extra_preargs)
        order = sorted(objects, key=lambda obj: -_cost(build[obj][0]))
        jobs = min(build_jobs(), len(order)) or 1
        say(announcement([build[obj][0] for obj in order], jobs))
        start = time.perf_counter()

        def one(obj):
            t0 = time.perf_counter()
            src, ext = build[obj]
            compiler._compile(obj, src, ext, cc_args, extra_postargs, pp_opts)
            return src, time.perf_counter() - t0

        with ThreadPool(jobs) as pool:
            for done, (src, seconds) in enumerate(pool.imap_unordered(one, order), 1):
                say(f"compiled {src} ({done} of {len(order)}, {_minutes(seconds)})")
        say(f"the kernel's units compiled in {_minutes(time.perf_counter() - start)}; linking")
        return objects

    ccompiler.CCompiler.compile = compile_units
