"""The one opener of every input file: a regular file, within a size limit, then its bytes.

Every reader of flexarm (URDF, spec file, configuration, playback archive,
sweep journal) goes through :func:`read_file_bytes` (or :func:`open_regular_file`
where a library wants a file object, :func:`read_text` for UTF-8 text), which:

* takes the path as a ``str`` or ``os.PathLike`` (anything else is named);
* looks at it with ``os.stat`` first, **without opening it**: a folder, a FIFO
  (named pipe), a socket or a device is refused by what it is. A FIFO opened
  for reading blocks until a writer appears, and ``/dev/zero`` never ends: both
  hung a reader that opened first;
* opens it non-blocking and checks again on the open descriptor (the path may
  have been replaced in between), then refuses a file larger than the reader's
  limit before reading a byte of it, and reads at most the limit;
* decodes text as UTF-8, with or without a byte-order mark (editors on Windows
  write one; Python's TOML parser refuses it).

The limits are per kind of file (:data:`FILE_LIMITS`), each far above any real
file of that kind and far below what would exhaust memory:
a URDF 256 MiB (a 60 MB URDF of meshes and comments is valid), a spec file or
configuration 16 MiB (the largest shipped one is 6 KiB), a playback archive
4 GiB (a 1-hour run of a large pair), a sweep journal 1 GiB (10^5 points, the
largest grid, at about 1 KiB each).

Every failure is one :class:`~flexarm.exceptions.FlexarmError` built by the
caller's ``fail(problem, expected)``, so that a URDF's error stays a
:class:`~flexarm.exceptions.URDFError` and a configuration's an
:class:`~flexarm.exceptions.InvalidInputError` naming its field.
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .exceptions import FlexarmError, InvalidInputError

__all__ = [
    "FILE_LIMITS",
    "check_not_an_input",
    "field_error",
    "open_regular_file",
    "read_file_bytes",
    "read_text",
]

_MIB = 2**20
#: Largest file each reader accepts [B] (module docstring).
FILE_LIMITS = {
    "urdf": 256 * _MIB,
    "toml": 16 * _MIB,
    "playback": 4096 * _MIB,
    "journal": 1024 * _MIB,
}

#: What ``stat`` says a path is, for the message.
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)

Fail = Callable[[str, str], FlexarmError]


def field_error(name: str, path: Any, what: str, error=InvalidInputError) -> Fail:
    """``fail`` of an input named ``name`` (``config``, ``--spec``): ``error(name, path, ...)``.

    Args:
        name: The field or option as the user wrote it.
        path: The path given.
        what: What the file should be (``"a TOML configuration file"``).
        error: An :class:`~flexarm.exceptions.InvalidInputError` class.
    """

    def fail(problem: str, expected: str) -> FlexarmError:
        return error(name, str(path), f"{expected} ({what})", problem)

    return fail


def _kind(mode: int) -> str | None:
    """What a non-regular file is (``None`` for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    return next((text for test, text in _KINDS if test(mode)), "not a regular file")


def _size_text(n: int) -> str:
    return f"{n / _MIB:.1f} MiB" if n >= _MIB else f"{n} B"


def _checked_path(path: Any, fail: Fail) -> Path:
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike) or not str(path):
        raise fail(f"got {type(path).__name__} {path!r}"[:200], "a file path")
    if "\x00" in str(path):
        raise fail("the path holds a NUL character", "a file path")
    return Path(path)


def _stat(p: Path, fail: Fail, opened: int | None = None) -> os.stat_result:
    try:
        st = os.fstat(opened) if opened is not None else os.stat(p)
    except FileNotFoundError:
        raise fail("not found", "an existing file") from None
    except OSError as exc:
        raise fail(exc.strerror or str(exc), "a readable file") from exc
    kind = _kind(st.st_mode)
    if kind == "a folder":
        raise fail("is a folder", "a file, not a folder")
    if kind is not None:
        raise fail(f"is {kind}, refused without reading it", "a regular file")
    return st


@contextlib.contextmanager
def open_regular_file(path: Any, fail: Fail, limit: int) -> Iterator[io.BufferedReader]:
    """A binary file object of the regular file ``path`` of at most ``limit`` bytes.

    Raises:
        FlexarmError: ``fail(problem, expected)`` for a path that is no
            string, does not exist, is a folder, FIFO, socket or device (never
            opened), cannot be opened, or is larger than ``limit``.
    """
    p = _checked_path(path, fail)
    _stat(p, fail)  # before opening: a FIFO is never opened
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise fail(exc.strerror or str(exc), "a readable file") from exc
    try:
        st = _stat(p, fail, opened=fd)  # the path may have changed since
        if st.st_size > limit:
            raise fail(
                f"it is {_size_text(st.st_size)}, more than the limit {_size_text(limit)}",
                f"a file of at most {_size_text(limit)}",
            )
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        fh = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with fh:
        yield fh


def read_file_bytes(path: Any, fail: Fail, limit: int) -> bytes:
    """The bytes of the regular file ``path`` (at most ``limit``; see :func:`open_regular_file`)."""
    with open_regular_file(path, fail, limit) as fh:
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise fail(exc.strerror or str(exc), "a readable file") from exc
    if len(data) > limit:  # grew while being read
        raise fail(f"it is more than the limit {_size_text(limit)}", "a smaller file")
    return data


def read_text(path: Any, fail: Fail, limit: int) -> str:
    """The UTF-8 text of the regular file ``path``, a leading byte-order mark dropped.

    Raises:
        FlexarmError: as :func:`read_file_bytes`, or bytes that are not UTF-8.
    """
    data = read_file_bytes(path, fail, limit)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(f"undecodable byte at offset {exc.start}", "UTF-8 text") from exc


def check_not_an_input(name: str, output: Any, inputs, error=InvalidInputError) -> None:
    """Refuse an output path that is one of the ``inputs`` (writing it would destroy it).

    Args:
        name: The output's field or option (``--output``, ``output``).
        output: The file to be written.
        inputs: The files read to write it (paths; other values are ignored).
    """
    if not isinstance(output, str | os.PathLike) or not str(output):
        return
    target = Path(output)
    for source in inputs:
        if not isinstance(source, str | os.PathLike) or not str(source):
            continue
        try:
            same = target.exists() and os.path.samefile(target, source)
        except OSError:
            same = False
        if same:
            raise error(name, str(output), "a file other than the input", f"it is {str(source)!r}")
