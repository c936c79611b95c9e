"""flexarm's PEP 517 build backend: setuptools', plus the kernel's build requirements on demand.

Compiling the kernel needs Pinocchio, ProxSuite, Eigen and Boost in the build
environment (about 600 MB of wheels, most of a reinstall's time when nothing is
compiled). They are listed in ``[tool.flexarm.kernel-build] requires`` of
``pyproject.toml`` as exact pins, and this backend asks pip for them only when
the kernel cache (``kernel/build_cache.py``) holds no library built from exactly
the same inputs; with the pins exact, the versions in the key are known before
anything is installed. Any doubt (an unreadable cache, an error while keying)
asks for them, and the build compiles.
"""

from __future__ import annotations

import sys
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403  (every other hook is setuptools')

_KERNEL = Path(__file__).resolve().parent
if str(_KERNEL) not in sys.path:
    sys.path.insert(0, str(_KERNEL))

import build_cache  # noqa: E402
import parallel_compile  # noqa: E402


def _kernel_requires() -> list[str]:
    source_root = _KERNEL.parent
    pins = build_cache.pinned_requirements(source_root)
    try:
        entry = build_cache.cached_entry(source_root)
    except Exception as exc:  # any doubt: compile
        parallel_compile.say(f"kernel cache not consulted ({exc})")
        return pins
    if entry is None:
        parallel_compile.say(
            "the C++ kernel is not compiled yet: installing its build requirements (Pinocchio, "
            "ProxSuite, Eigen, Boost: about 600 MB), then compiling it (a few minutes; "
            "docs/install.md)"
        )
        return pins
    parallel_compile.say(f"the kernel is cached ({entry}): reusing it, nothing to compile")
    return []


def get_requires_for_build_wheel(config_settings=None):
    return _setuptools.get_requires_for_build_wheel(config_settings) + _kernel_requires()


def get_requires_for_build_editable(config_settings=None):
    return _setuptools.get_requires_for_build_editable(config_settings) + _kernel_requires()
