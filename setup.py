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
from pathlib import Path

from pybind11.setup_helpers import ParallelCompile, build_ext
from setuptools import setup

# Up to two translation units at once (the dynamics and serialization ones take
# about a minute each); NPY_NUM_BUILD_JOBS overrides.
ParallelCompile("NPY_NUM_BUILD_JOBS", default=2).install()


HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "kernel"))
import build_cache  # noqa: E402  (kernel/build_cache.py)
from kernel_extension import kernel_extension  # noqa: E402  (kernel/kernel_extension.py)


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
            print(f"flexarm: reusing the compiled kernel {root / key} (same inputs)", flush=True)
            return None
        super().build_extension(ext)
        if target.is_file():
            try:
                build_cache.store(root, key, target, inputs)
            except OSError as exc:  # a read-only source tree: no cache, same build
                print(f"flexarm: kernel cache not written ({exc})", flush=True)
        return None


setup(ext_modules=[kernel_extension()], cmdclass={"build_ext": CachedBuildExt})
