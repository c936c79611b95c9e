"""Compile once: the content-keyed cache of flexarm's compiled kernel (used by ``setup.py``).

A build keys the extension by everything that goes into it (:func:`kernel_key`:
the bytes of ``kernel/`` and of ``setup.py``, the compile and link arguments, the
compiler's command and ``--version`` banner, the compiler environment variables,
the Python version and ABI suffix, the platform, the run-time library path and
the versions of the distributions whose headers or libraries are compiled in)
and keeps the built library in ``<root>/<key>/`` with a manifest of those inputs
and the library's SHA-256. A build whose key is present copies the library
(:func:`fetch`) instead of compiling; any change of an input is another key, and
an entry whose library does not match its recorded SHA-256 is removed, never
used. The root is ``build/kernel-cache`` of the source tree, or
``$FLEXARM_KERNEL_CACHE``; ``FLEXARM_KERNEL_CACHE=off`` disables the cache.

This file is plain Python with no dependency beyond the standard library, so
that ``setup.py`` and the tests import it by path.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

#: Distributions in the build environment whose code goes into the extension
#: besides the kernel-build pins of pyproject.toml (which all do).
BASE_DISTRIBUTIONS = ("pybind11",)
#: Environment variables that change what the compiler produces.
COMPILER_ENVIRONMENT = ("CC", "CXX", "CFLAGS", "CXXFLAGS", "CPPFLAGS", "LDFLAGS")
CACHE_ENV = "FLEXARM_KERNEL_CACHE"


def distribution_version(name: str) -> str:
    """Installed version of ``name`` in this (build) environment, or ``"absent"``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "absent"


def compiler_identity(command: list[str]) -> str:
    """Exit status and ``--version`` banner of the compiler (``"unavailable: ..."``)."""
    if not command:
        return "unavailable: no command"
    try:
        out = subprocess.run(
            [command[0], "--version"], capture_output=True, text=True, timeout=60, check=False
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return f"unavailable: {exc}"
    return f"{out.returncode}:{out.stdout.strip()}"


def pinned_requirements(source_root: Path) -> list[str]:
    """``[tool.flexarm.kernel-build] requires`` of ``pyproject.toml`` (exact pins)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    conf = tomllib.loads((source_root / "pyproject.toml").read_text(encoding="utf-8"))
    pins = list(conf["tool"]["flexarm"]["kernel-build"]["requires"])
    for req in pins:
        if "==" not in req or any(c in req for c in "<>~!*,;"):
            raise ValueError(
                f"kernel-build requirement {req!r} is not an exact pin (name==version)"
            )
    return pins


def build_versions(source_root: Path) -> dict[str, str]:
    """Version of every distribution that goes into the build.

    The installed version where the distribution is installed (in the build
    environment, or the running one with ``--no-build-isolation``), else its
    exact pin: the version pip will install for the build.
    """
    out = {}
    for req in pinned_requirements(source_root):
        name, pinned = (part.strip() for part in req.split("==", 1))
        installed = distribution_version(name)
        out[name.lower()] = pinned if installed == "absent" else installed
    for name in BASE_DISTRIBUTIONS:
        out[name] = distribution_version(name)
    return out


def compiler_commands() -> tuple[list[str], list[str]]:
    """The C/C++ compile and link commands setuptools' ``build_ext`` will use."""
    from setuptools._distutils import ccompiler
    from setuptools._distutils import sysconfig as dist_sysconfig

    compiler = ccompiler.new_compiler()
    dist_sysconfig.customize_compiler(compiler)
    return list(getattr(compiler, "compiler_so", []) or []), list(
        getattr(compiler, "linker_so", []) or []
    )


def source_digests(source_root: Path) -> dict[str, str]:
    """SHA-256 of every file under ``kernel/`` and of ``setup.py``, by relative path."""
    files = sorted(p for p in (source_root / "kernel").rglob("*") if p.is_file())
    files = [p for p in files if "__pycache__" not in p.parts]
    out = {str(p.relative_to(source_root)): _sha256(p) for p in files}
    out["setup.py"] = _sha256(source_root / "setup.py")
    return out


def kernel_inputs(source_root: Path, ext) -> dict:
    """Everything that goes into the built library, as a JSON-able dict."""
    compiler_command, linker_command = compiler_commands()
    return {
        "files": source_digests(source_root),
        "compile_args": list(ext.extra_compile_args),
        "link_args": list(ext.extra_link_args),
        "define_macros": [list(m) for m in ext.define_macros],
        "libraries": list(ext.libraries),
        "runtime_library_dirs": list(ext.runtime_library_dirs),
        "compiler_command": list(compiler_command),
        "linker_command": list(linker_command),
        "compiler": compiler_identity(list(compiler_command)),
        "environment": {k: os.environ.get(k, "") for k in COMPILER_ENVIRONMENT},
        "python": sys.version,
        "ext_suffix": sysconfig.get_config_var("EXT_SUFFIX"),
        "platform": sysconfig.get_platform(),
        "versions": build_versions(source_root),
    }


def kernel_key(inputs: dict) -> str:
    """Key of a build: the SHA-256 of its inputs (canonical JSON), 32 hex digits."""
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:32]


def cache_root(source_root: Path) -> Path | None:
    """Where the cache lives (``None``: disabled by ``FLEXARM_KERNEL_CACHE=off``)."""
    where = os.environ.get(CACHE_ENV, "").strip()
    if where.lower() in {"off", "0", "no", "false"}:
        return None
    return Path(where).expanduser() if where else source_root / "build" / "kernel-cache"


def library_name() -> str:
    """File name of the built extension (``_kernel`` and this Python's ABI suffix)."""
    return "_kernel" + sysconfig.get_config_var("EXT_SUFFIX")


def valid_entry(root: Path, key: str, name: str) -> Path | None:
    """The cache entry of ``key`` if its library matches its manifest, else ``None``.

    An entry that does not match (damaged, or a manifest of another key) is deleted.
    """
    entry = root / key
    cached, manifest = entry / name, entry / "manifest.json"
    if not (cached.is_file() and manifest.is_file()):
        return None
    try:
        record = json.loads(manifest.read_text())
    except (OSError, ValueError):
        record = {}
    if record.get("key") != key or record.get("sha256") != _sha256(cached):
        shutil.rmtree(entry, ignore_errors=True)
        return None
    return entry


def cached_entry(source_root: Path) -> Path | None:
    """The cache entry of the kernel as this environment would build it, if present."""
    root = cache_root(source_root)
    if root is None:
        return None
    from kernel_extension import kernel_extension

    key = kernel_key(kernel_inputs(source_root, kernel_extension()))
    return valid_entry(root, key, library_name())


def fetch(root: Path, key: str, target: Path) -> bool:
    """Copy the cached library of ``key`` to ``target``; ``False`` if there is none.

    An entry whose library's SHA-256 differs from its manifest is deleted.
    """
    entry = valid_entry(root, key, target.name)
    if entry is None:
        return False
    cached = entry / target.name
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = target.with_name(target.name + ".part")
    shutil.copy2(cached, staging)
    os.replace(staging, target)
    return True


def store(root: Path, key: str, target: Path, inputs: dict) -> Path:
    """Keep the freshly built ``target`` under ``key`` (atomically: staged, renamed)."""
    entry = root / key
    staging = root / f".{key}.{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    shutil.copy2(target, staging / target.name)
    record = {"key": key, "sha256": _sha256(target), "inputs": inputs}
    (staging / "manifest.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    shutil.rmtree(entry, ignore_errors=True)
    os.replace(staging, entry)
    return entry


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
