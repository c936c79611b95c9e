"""The definition of flexarm's compiled kernel extension (``flexarm._kernel``).

Shared by ``setup.py`` (which builds it) and ``kernel/flexarm_build_backend.py``
(which keys it before the build environment holds Pinocchio, to decide whether
the heavy build requirements are needed at all). It compiles against the
headers and libraries that the ``pin`` (``libpinocchio``), ``proxsuite``,
``cmeel-eigen`` and ``cmeel-boost`` wheels install in their cmeel prefix
(``site-packages/cmeel.prefix``), with the compile definitions Pinocchio's CMake
configuration exports. Needs only ``pybind11`` and the standard library.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension

SOURCES = [
    "kernel/bindings.cpp",
    "kernel/src/step.cpp",
    "kernel/src/sensors.cpp",
    "kernel/src/kkt.cpp",
    "kernel/src/tree.cpp",
    "kernel/src/schur.cpp",
    "kernel/src/control.cpp",
    "kernel/src/hybrid_law.cpp",
    "kernel/src/hybrid_terms.cpp",
    "kernel/src/model_io.cpp",
    "kernel/src/law_kinematics.cpp",
    "kernel/src/box_qp.cpp",
    "kernel/src/law_terms.cpp",
    "kernel/src/lookahead.cpp",
    "kernel/src/qp_law.cpp",
    "kernel/src/qp_run.cpp",
]


def cmeel_prefixes() -> list[Path]:
    """The ``cmeel.prefix`` folders on ``sys.path`` (build environment first)."""
    seen, out = set(), []
    for entry in sys.path:
        p = Path(entry or ".") / "cmeel.prefix"
        if p.is_dir() and p.resolve() not in seen:
            seen.add(p.resolve())
            out.append(p)
    return out


def find(subdir: str) -> Path | None:
    """First cmeel prefix holding ``subdir``."""
    for prefix in cmeel_prefixes():
        if (prefix / subdir).exists():
            return prefix
    return None


def kernel_extension() -> Pybind11Extension:
    """The extension, with include and library folders of the current environment."""
    pin_prefix = find("include/pinocchio") or Path("cmeel.prefix")
    eigen_prefix = find("include/eigen3/Eigen") or pin_prefix
    proxsuite_prefix = find("include/proxsuite") or pin_prefix
    boost_prefix = find("include/boost") or pin_prefix
    prefixes = (pin_prefix, proxsuite_prefix, boost_prefix, eigen_prefix)
    include_dirs = [
        "kernel",
        *dict.fromkeys(str(p / "include") for p in prefixes),
        str(eigen_prefix / "include" / "eigen3"),
    ]
    # Run time: the cmeel prefix of the environment flexarm is installed into (its
    # purelib, which pip's isolated build shares with the target interpreter), and
    # the one beside a non-editable install. flexarm.kernel also imports pinocchio
    # first, so its libraries are loaded whatever the rpath finds.
    target_lib = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "lib"
    return Pybind11Extension(
        "flexarm._kernel",
        sources=list(SOURCES),
        include_dirs=include_dirs,
        library_dirs=[str(pin_prefix / "lib")],
        libraries=["pinocchio_default", "boost_serialization"],
        runtime_library_dirs=[str(target_lib), "$ORIGIN/../cmeel.prefix/lib"],
        define_macros=[
            ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
            ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
            ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
            ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
            ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
        ],
        # No -march/-ffast-math: the portable SSE2 code path, as ProxSuite's portable
        # build that flexarm loads in Python, so that results are reproducible. -O3
        # (GCC's inlining and loop optimisations, no reassociation) gives the same bits
        # as -O2 and a ~4 % quicker step (docs/performance.md, "The build's
        # optimisation level").
        extra_compile_args=[
            "-O3",
            "-g0",
            "-Wno-deprecated-declarations",
            "-Wno-maybe-uninitialized",
        ],
        cxx_std=17,
        optional=True,
    )
