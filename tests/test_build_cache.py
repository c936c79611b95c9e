"""Compile once: the kernel's build cache (``kernel/build_cache.py``, used by ``setup.py``).

The cache must reuse a library only for exactly the same inputs and never hand
out a damaged or mismatched one. Checked on a copy of the real sources.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest

REPO = Path(__file__).resolve().parents[1]


def _load_build_cache():
    spec = importlib.util.spec_from_file_location("build_cache", REPO / "kernel" / "build_cache.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bc = _load_build_cache()


def _ext(**changes):
    base = {
        "extra_compile_args": ["-O2", "-g0"],
        "extra_link_args": [],
        "define_macros": [("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None)],
        "libraries": ["pinocchio_default"],
        "runtime_library_dirs": ["/x/lib"],
    }
    base.update(changes)
    return SimpleNamespace(**base)


@pytest.fixture
def tree(tmp_path):
    """A copy of the sources the key covers (``kernel/`` and ``setup.py``)."""
    shutil.copytree(
        REPO / "kernel", tmp_path / "kernel", ignore=shutil.ignore_patterns("__pycache__")
    )
    shutil.copy2(REPO / "setup.py", tmp_path / "setup.py")
    shutil.copy2(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _key(tree, ext=None):
    return bc.kernel_key(bc.kernel_inputs(tree, ext or _ext()))


def test_same_inputs_same_key(tree):
    assert _key(tree) == _key(tree)
    inputs = bc.kernel_inputs(tree, _ext())
    assert set(inputs["files"]) >= {"setup.py", "kernel/src/step.cpp", "kernel/bindings.cpp"}


@pytest.mark.parametrize(
    "path", ["kernel/src/step.cpp", "kernel/src/kernel.hpp", "kernel/bindings.cpp", "setup.py"]
)
def test_any_source_byte_changes_the_key(tree, path):
    before = _key(tree)
    with (tree / path).open("a") as f:
        f.write(" ")
    assert _key(tree) != before


def test_new_source_file_changes_the_key(tree):
    before = _key(tree)
    (tree / "kernel" / "src" / "extra.hpp").write_text("// new\n")
    assert _key(tree) != before


@pytest.mark.parametrize(
    "change",
    [
        {"extra_compile_args": ["-O3", "-g0"]},
        {"define_macros": []},
        {"libraries": ["pinocchio_default", "boost_serialization"]},
        {"runtime_library_dirs": ["/y/lib"]},
    ],
)
def test_flags_change_the_key(tree, change):
    assert _key(tree, _ext(**change)) != _key(tree)


def test_versions_compiler_and_environment_change_the_key(tree, monkeypatch):
    before = _key(tree)
    monkeypatch.setenv("CC", "clang")
    assert _key(tree) != before
    monkeypatch.delenv("CC")
    monkeypatch.setenv("CFLAGS", "-march=native")
    assert _key(tree) != before
    monkeypatch.delenv("CFLAGS")
    assert _key(tree) == before
    real = bc.distribution_version
    monkeypatch.setattr(bc, "distribution_version", lambda n: "9.9.9" if n == "pin" else real(n))
    assert _key(tree) != before


def test_a_changed_pin_changes_the_key(tree, monkeypatch):
    """Before the build environment exists the key uses the pins; another pin, another key."""
    real = bc.distribution_version
    monkeypatch.setattr(
        bc, "distribution_version", lambda n: real(n) if n == "pybind11" else "absent"
    )
    before = _key(tree)
    assert bc.build_versions(tree)["pin"] == "4.1.0"
    text = (tree / "pyproject.toml").read_text().replace('"proxsuite==0.8.0"', '"proxsuite==0.8.1"')
    (tree / "pyproject.toml").write_text(text)
    assert _key(tree) != before


def test_kernel_build_requirements_are_exact_pins(tree):
    pins = bc.pinned_requirements(tree)
    assert {p.split("==")[0] for p in pins} >= {"pin", "proxsuite", "cmeel-eigen", "cmeel-boost"}
    text = (tree / "pyproject.toml").read_text()
    (tree / "pyproject.toml").write_text(
        text.replace('"cmeel-boost==1.90.0"', '"cmeel-boost~=1.90"')
    )
    with pytest.raises(ValueError, match="not an exact pin"):
        bc.pinned_requirements(tree)


def test_missing_compiler_is_an_input_not_a_crash(tree, monkeypatch):
    assert bc.compiler_identity(["/nonexistent/c++"]).startswith("unavailable")
    before = _key(tree)
    monkeypatch.setenv("CC", "/nonexistent/c++")
    assert _key(tree) != before


def test_the_backend_looks_up_what_setup_stores(tree, monkeypatch):
    """The key the backend computes before any build requirement is setup.py's key."""
    import sys

    # The tree's own cache (build/kernel-cache), not one the user's environment names.
    monkeypatch.delenv(bc.CACHE_ENV, raising=False)

    sys.path.insert(0, str(REPO / "kernel"))
    try:
        from kernel_extension import kernel_extension
    finally:
        sys.path.remove(str(REPO / "kernel"))
    key = bc.kernel_key(bc.kernel_inputs(tree, kernel_extension()))
    built = tree / "lib" / bc.library_name()
    built.parent.mkdir()
    built.write_bytes(b"library")
    assert bc.cached_entry(tree) is None
    root = tree / "build" / "kernel-cache"
    bc.store(root, key, built, {})
    assert bc.cached_entry(tree) == root / key


def test_store_then_fetch_gives_the_same_bytes(tmp_path):
    built = tmp_path / "out" / "_kernel.so"
    built.parent.mkdir()
    built.write_bytes(b"\x7fELF built library")
    root = tmp_path / "cache"
    bc.store(root, "k1", built, {"x": 1})
    target = tmp_path / "dest" / "_kernel.so"
    assert bc.fetch(root, "k1", target)
    assert target.read_bytes() == built.read_bytes()
    assert not bc.fetch(root, "k2", tmp_path / "dest" / "other.so")


def test_damaged_or_mismatched_entries_are_removed_not_used(tmp_path):
    built = tmp_path / "_kernel.so"
    built.write_bytes(b"library")
    root = tmp_path / "cache"
    entry = bc.store(root, "k1", built, {})
    (entry / "_kernel.so").write_bytes(b"librarz")  # one byte flipped
    target = tmp_path / "dest" / "_kernel.so"
    assert not bc.fetch(root, "k1", target)
    assert not entry.exists() and not target.exists()
    entry = bc.store(root, "k1", built, {})
    record = json.loads((entry / "manifest.json").read_text())
    record["key"] = "k0"
    (entry / "manifest.json").write_text(json.dumps(record))
    assert not bc.fetch(root, "k1", target)
    entry = bc.store(root, "k1", built, {})
    (entry / "manifest.json").write_text("{not json")
    assert not bc.fetch(root, "k1", target)


def test_cache_root_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv(bc.CACHE_ENV, raising=False)
    assert bc.cache_root(tmp_path) == tmp_path / "build" / "kernel-cache"
    monkeypatch.setenv(bc.CACHE_ENV, str(tmp_path / "c"))
    assert bc.cache_root(tmp_path) == tmp_path / "c"
    monkeypatch.setenv(bc.CACHE_ENV, "off")
    assert bc.cache_root(tmp_path) is None
