"""Build of flexarm's compiled step kernel (``flexarm._kernel``).

Everything else about the package is in ``pyproject.toml``; this file only adds
the C++ extension. It compiles against the headers and libraries that the
``pin`` (``libpinocchio``), ``proxsuite``, ``cmeel-eigen`` and ``cmeel-boost``
wheels install in their cmeel prefix (``site-packages/cmeel.prefix``), with the
compile definitions Pinocchio's CMake configuration exports. The extension is
optional: if it does not compile, the install still succeeds and flexarm runs
its Python path (``flexarm.kernel`` says so on import).

**Compile once** (``kernel/build_cache.py``): the built library is kept under a
key of everything that goes into it (sources, this file, flags, compiler,
Python ABI, library path, the versions of pin/proxsuite/cmeel-*/pybind11), in
``build/kernel-cache/`` (or ``$FLEXARM_KERNEL_CACHE``); a build with the same
key copies it instead of compiling, any other key compiles anew.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension, build_ext
from setuptools import setup

# Up to two translation units at once (the dynamics and serialization ones take
# about a minute each); NPY_NUM_BUILD_JOBS overrides.
ParallelCompile("NPY_NUM_BUILD_JOBS", default=2).install()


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


pin_prefix = find("include/pinocchio") or Path("cmeel.prefix")
eigen_prefix = find("include/eigen3/Eigen") or pin_prefix
proxsuite_prefix = find("include/proxsuite") or pin_prefix
boost_prefix = find("include/boost") or pin_prefix
include_dirs = [
    "kernel",
    *dict.fromkeys(
        str(p / "include") for p in (pin_prefix, proxsuite_prefix, boost_prefix, eigen_prefix)
    ),
    str(eigen_prefix / "include" / "eigen3"),
]
library_dirs = [str(pin_prefix / "lib")]
# Run time: the cmeel prefix of the environment flexarm is installed into (its
# purelib, which pip's isolated build shares with the target interpreter), and
# the one beside a non-editable install. flexarm.kernel also imports pinocchio
# first, so its libraries are loaded whatever the rpath finds.
target_lib = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "lib"
rpaths = [str(target_lib), "$ORIGIN/../cmeel.prefix/lib"]

kernel = Pybind11Extension(
    "flexarm._kernel",
    sources=[
        "kernel/bindings.cpp",
        "kernel/src/step.cpp",
        "kernel/src/kkt.cpp",
        "kernel/src/control.cpp",
        "kernel/src/model_io.cpp",
    ],
    include_dirs=include_dirs,
    library_dirs=library_dirs,
    libraries=["pinocchio_default", "boost_serialization"],
    runtime_library_dirs=rpaths,
    define_macros=[
        ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
        ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
        ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
        ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
        ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
    ],
    # No -march/-ffast-math: the portable SSE2 code path, as ProxSuite's portable
    # build that flexarm loads in Python, so that results are reproducible.
    extra_compile_args=["-O2", "-g0", "-Wno-deprecated-declarations", "-Wno-maybe-uninitialized"],
    cxx_std=17,
    optional=True,
)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "kernel"))
import build_cache  # noqa: E402  (kernel/build_cache.py: standard library only)


class CachedBuildExt(build_ext):
    """``build_ext`` that reuses a library built from exactly the same inputs."""

    def build_extension(self, ext):
        root = build_cache.cache_root(HERE)
        if root is None:
            return super().build_extension(ext)
        target = Path(self.get_ext_fullpath(ext.name))
        compiler_so = getattr(self.compiler, "compiler_so", None) or ["c++"]
        linker_so = getattr(self.compiler, "linker_so", None) or []
        inputs = build_cache.kernel_inputs(HERE, ext, compiler_so, linker_so)
        key = build_cache.kernel_key(inputs)
        if build_cache.fetch(root, key, target):
            print(f"flexarm: reusing the compiled kernel {root / key} (same inputs)", flush=True)
            return None
        super().build_extension(ext)
        if target.is_file():
            try:
                build_cache.store(root, key, target, inputs)
            except OSError as exc:  # a read-only source tree: no cache, same build
                print(f"flexarm: kernel cache not written ({exc})", flush=True)
        return None


setup(ext_modules=[kernel], cmdclass={"build_ext": CachedBuildExt})
