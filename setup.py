"""Build of flexarm's compiled step kernel (``flexarm._kernel``).

Everything else about the package is in ``pyproject.toml``; this file only adds
the C++ extension. It compiles against the headers and libraries that the
``pin`` (``libpinocchio``), ``proxsuite``, ``cmeel-eigen`` and ``cmeel-boost``
wheels install in their cmeel prefix (``site-packages/cmeel.prefix``), with the
compile definitions Pinocchio's CMake configuration exports. The extension is
optional: if it does not compile, the install still succeeds and flexarm runs
its Python path (``flexarm.kernel`` says so on import).

**In parallel, and said** (``kernel/parallel_compile.py``): the units one per
core, longest first, each announced with its time, on the terminal too.

**Compile once** (``kernel/build_cache.py``): the built library is kept under a
key of everything that goes into it (sources, this file, flags, compiler,
Python ABI, library path, the versions of pin/proxsuite/cmeel-*/pybind11), in
``build/kernel-cache/`` (or ``$FLEXARM_KERNEL_CACHE``); a build with the same
key copies it instead of compiling, any other key compiles anew.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pybind11.setup_helpers import build_ext
from setuptools import setup

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "kernel"))
import build_cache  # noqa: E402  (kernel/build_cache.py)
import parallel_compile  # noqa: E402  (kernel/parallel_compile.py)
from kernel_extension import kernel_extension  # noqa: E402  (kernel/kernel_extension.py)

# The translation units in parallel, longest first, one per core (FLEXARM_BUILD_JOBS or
# NPY_NUM_BUILD_JOBS overrides), and the install told what it compiles and for how long
# (on the terminal too: pip hides a backend's output), kernel/parallel_compile.py.
parallel_compile.install()


class CachedBuildExt(build_ext):
    """``build_ext`` that reuses a library built from exactly the same inputs."""

    def build_extension(self, ext):
        root = build_cache.cache_root(HERE)
        if root is None:
            return super().build_extension(ext)
        target = Path(self.get_ext_fullpath(ext.name))
        inputs = build_cache.kernel_inputs(HERE, ext)
        key = build_cache.kernel_key(inputs)
        if build_cache.fetch(root, key, target):
            parallel_compile.say(f"reusing the compiled kernel {root / key} (same inputs)")
            return None
        super().build_extension(ext)
        if target.is_file():
            try:
                build_cache.store(root, key, target, inputs)
            except OSError as exc:  # a read-only source tree: no cache, same build
                parallel_compile.say(f"kernel cache not written ({exc})")
        return None


setup(ext_modules=[kernel_extension()], cmdclass={"build_ext": CachedBuildExt})
