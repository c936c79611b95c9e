"""flexarm's own files (the ADAM URDF and spec, the example configurations) from anywhere.

A configuration, or a command-line path, may name one of the files flexarm
ships as ``flexarm:<path>``, ``<path>`` relative to the repository root, for
example ``flexarm:urdf/adam_arm.urdf``, ``flexarm:urdf/adam_arm_spec.toml`` or
``flexarm:examples/adam_pair.toml``. In a wheel (non-editable install) the
``urdf/`` and ``examples/`` folders are package data installed inside the
``flexarm`` package (``pyproject.toml``: packages ``flexarm.urdf`` and
``flexarm.examples``); in a source checkout or an editable install they are
the repository's own folders next to ``flexarm/``.
"""

from __future__ import annotations

from pathlib import Path

from .exceptions import InvalidInputError

__all__ = [
    "ERD_PREFIX",
    "PACKAGE_FOLDERS",
    "PACKAGE_PREFIX",
    "example_robot_file",
    "input_path",
    "package_file",
    "package_roots",
]

#: Prefix of a path inside flexarm's own files.
PACKAGE_PREFIX = "flexarm:"
#: Prefix of a path under example-robot-data's ``robots/`` folder.
ERD_PREFIX = "example-robot-data:"
#: The folders a ``flexarm:`` path may name (shipped as package data).
PACKAGE_FOLDERS = ("urdf", "examples")


def package_roots() -> tuple[Path, ...]:
    """Where ``flexarm:`` paths are looked up: the installed package, then the checkout."""
    here = Path(__file__).resolve().parent
    return (here, here.parent)


def package_file(value: str, field: str = "path") -> Path:
    """The file named by ``flexarm:<folder>/<name>``.

    Args:
        value: The path as the user wrote it, with its ``flexarm:`` prefix.
        field: Name of the field it came from (for the error message).

    Raises:
        InvalidInputError: not a ``flexarm:`` path, a folder other than
            :data:`PACKAGE_FOLDERS`, or no such file.
    """
    if not isinstance(value, str) or not value.startswith(PACKAGE_PREFIX):
        raise InvalidInputError(field, value, f"a path starting with {PACKAGE_PREFIX!r}")
    rel = Path(value[len(PACKAGE_PREFIX) :])
    if (
        rel.is_absolute()
        or not rel.parts
        or rel.parts[0] not in PACKAGE_FOLDERS
        or ".." in rel.parts
    ):
        raise InvalidInputError(
            field,
            value,
            f"{PACKAGE_PREFIX}<folder>/<file> with <folder> one of {', '.join(PACKAGE_FOLDERS)}",
        )
    for root in package_roots():
        path = root / rel
        if path.is_file():
            return path
    shipped = sorted(
        f"{PACKAGE_PREFIX}{p.relative_to(root).as_posix()}"
        for root in package_roots()
        for folder in PACKAGE_FOLDERS
        if (root / folder).is_dir()
        for p in (root / folder).iterdir()
        if p.is_file() and p.suffix in (".urdf", ".toml")
    )
    raise InvalidInputError(
        field, value, "one of flexarm's own files", f"shipped: {', '.join(shipped) or 'none'}"
    )


def example_robot_file(value: str, field: str = "path") -> Path:
    """The file named by ``example-robot-data:<path>`` (under that package's ``robots/``).

    Raises:
        InvalidInputError: example-robot-data is not installed (field ``field``).
    """
    try:
        import cmeel
    except ImportError as exc:  # pragma: no cover (a dependency of flexarm)
        raise InvalidInputError(field, value, "an installed example-robot-data") from exc
    root = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share"
    return root / "example-robot-data" / "robots" / value[len(ERD_PREFIX) :]


def input_path(value: str, field: str = "path") -> str:
    """A command-line path: ``flexarm:<folder>/<file>``, ``example-robot-data:<path>`` or as written.

    The same prefixes a configuration file takes (:func:`flexarm.control.config.tables.resolve_path`).
    """
    if value.startswith(PACKAGE_PREFIX):
        return str(package_file(value, field))
    if value.startswith(ERD_PREFIX):
        return str(example_robot_file(value, field))
    return value
