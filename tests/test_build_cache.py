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
    return tmp_path


def _key(tree, ext=None, compiler=("c++",)):
    return bc.kernel_key(bc.kernel_inputs(tree, ext or _ext(), list(compiler), []))


def test_same_inputs_same_key(tree):
    assert _key(tree) == _key(tree)
    inputs = bc.kernel_inputs(tree, _ext(), ["c++"], [])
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
    assert _key(tree, compiler=("clang++",)) != before
    monkeypatch.setenv("CXXFLAGS", "-march=native")
    assert _key(tree) != before
    monkeypatch.delenv("CXXFLAGS")
    real = bc.distribution_version
    monkeypatch.setattr(bc, "distribution_version", lambda n: "9.9.9" if n == "pin" else real(n))
    assert _key(tree) != before


def test_missing_compiler_is_an_input_not_a_crash(tree):
    ident = bc.compiler_identity(["/nonexistent/c++"])
    assert ident.startswith("unavailable")
    assert _key(tree, compiler=("/nonexistent/c++",)) != _key(tree)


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
