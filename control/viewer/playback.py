"""The playback a run leaves for ``flexarm view``: read and checked, never trusted.

:func:`load_playback` reads ``RUN_DIR/playback.npz`` and ``RUN_DIR/pair.urdf``
(written by :func:`flexarm.control.config.pair.run_pair`) into a frozen
:class:`Playback`. A file that is not an ``.npz`` archive, lacks a key, or
holds arrays of the wrong shape, type or values is refused with one
:class:`~flexarm.exceptions.InvalidInputError` naming the file and what is
wrong; a ``pair.urdf`` Pinocchio cannot read, with a
:class:`~flexarm.exceptions.URDFError`.

Keys of ``playback.npz``: ``t`` (N,) [s]; ``q`` (N, nq) [rad, m];
``e_idx_q`` (n_e,) and ``e_rest`` (n_e,) [m or rad], the deflection
coordinates and their rest values; ``object_size`` (3,) [m];
``transform_object_to_hand1`` (4, 4) and ``hand1_frame`` (the object frame
carried by hand 1, which is the object's simulated pose under the rigid grasp);
``locked_names``, ``locked_values`` [rad or m]; ``package_dirs``; ``name``.
Optional: ``object_position`` (N, 3) [m] and ``object_rotation`` (N, 3)
[rad] (rotation vector), the object's own simulated pose, used instead of
hand 1's when present (a free object, the compliant grasp).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexarm.exceptions import InvalidInputError
from flexarm.input_files import FILE_LIMITS, field_error, open_regular_file, read_text
from flexarm.input_numbers import MAX_MAGNITUDE

__all__ = ["REQUIRED_KEYS", "Playback", "load_playback"]

#: Keys every ``playback.npz`` must hold.
REQUIRED_KEYS = (
    "t", "q", "e_idx_q", "e_rest", "object_size", "transform_object_to_hand1",
    "hand1_frame", "locked_names", "locked_values", "package_dirs", "name",
)  # fmt: skip
_EXPECTED = "an .npz archive written by `flexarm run`"


@dataclass(frozen=True, eq=False)
class Playback:
    """A run to play back (see the module's docstring for the units).

    Attributes:
        path: The ``playback.npz`` file.
        urdf: Text of ``pair.urdf``.
        name: The run's name.
        t: Sample times ``(N,)`` [s].
        q: Configurations ``(N, nq)`` [rad, m].
        e_idx_q: Deflection coordinates in ``q``.
        e_rest: Their rest values.
        object_size: Box size ``(3,)`` [m].
        hand1_frame: Name of hand 1's grasp frame.
        hand1_M_object: Object frame in hand 1's grasp frame (4, 4).
        object_pose: ``(positions (N, 3), rotation vectors (N, 3))`` or ``None``.
        locked: Locked joints, name to value.
        package_dirs: Folders searched for ``package://`` meshes.
    """

    path: Path
    urdf: str
    name: str
    t: np.ndarray
    q: np.ndarray
    e_idx_q: np.ndarray
    e_rest: np.ndarray
    object_size: np.ndarray
    hand1_frame: str
    hand1_M_object: np.ndarray
    object_pose: tuple[np.ndarray, np.ndarray] | None
    locked: dict
    package_dirs: tuple[str, ...]


def _bad(path: Path, what: str) -> InvalidInputError:
    return InvalidInputError("playback.npz", str(path), _EXPECTED, what)


def _read_npz(path: Path) -> dict:
    """The arrays of the archive: a regular file of at most 4 GiB, unpacking to at most as much."""
    limit = FILE_LIMITS["playback"]
    try:
        with open_regular_file(path, field_error("playback.npz", path, _EXPECTED), limit) as fh:
            z = np.load(fh, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise _bad(path, "a single array, not an archive")
            with z:
                unpacked = sum(info.file_size for info in z.zip.infolist())
                if unpacked > limit:
                    raise _bad(path, f"its arrays unpack to {unpacked} B, more than {limit} B")
                return {k: z[k] for k in z.files}
    except InvalidInputError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise _bad(path, f"unreadable: {type(exc).__name__}: {exc}") from exc


def _array(path, d, key, ndim, dtype=float, finite=True):
    a = np.asarray(d[key])
    kinds = {float: "fiu", int: "iu", str: "U"}[dtype]
    if a.ndim != ndim or a.dtype.kind not in kinds:
        raise _bad(path, f"{key!r} has shape {a.shape} and dtype {a.dtype}, expected {ndim}-D {dtype.__name__}")  # fmt: skip
    if dtype is float:
        a = a.astype(float)
        if finite and not np.all(np.isfinite(a)):
            raise _bad(path, f"{key!r} holds NaN or inf")
        if finite and a.size and float(np.max(np.abs(a))) > MAX_MAGNITUDE:
            raise _bad(path, f"{key!r} holds values above {MAX_MAGNITUDE:g} (SI units)")
    return a


def load_playback(run_dir: str | Path) -> Playback:
    """Read and check the playback of ``run_dir`` (see the module's docstring).

    Raises:
        InvalidInputError: no such folder or files, or a bad ``playback.npz``.
    """
    run_dir = Path(run_dir)
    npz, urdf = run_dir / "playback.npz", run_dir / "pair.urdf"
    for f in (npz, urdf):
        if not f.exists():  # a FIFO or a folder there: the opener names it
            raise InvalidInputError(
                "run_dir", str(run_dir), "a folder written by `flexarm run`", f"no {f.name}"
            )
    d = _read_npz(npz)
    missing = [k for k in REQUIRED_KEYS if k not in d]
    if missing:
        raise _bad(npz, f"missing {', '.join(missing)}")
    t = _array(npz, d, "t", 1)
    q = _array(npz, d, "q", 2)
    if len(t) < 1 or len(q) != len(t) or np.any(np.diff(t) <= 0):
        raise _bad(npz, f"'t' ({len(t)} samples) must increase and match 'q' ({len(q)} rows)")
    e_idx = _array(npz, d, "e_idx_q", 1, int)
    e_rest = _array(npz, d, "e_rest", 1)
    if len(e_idx) != len(e_rest) or np.any(e_idx < 0) or np.any(e_idx >= q.shape[1]):
        raise _bad(npz, f"'e_idx_q' must index the {q.shape[1]} columns of 'q', one per 'e_rest'")
    size = _array(npz, d, "object_size", 1)
    if size.shape != (3,) or np.any(size <= 0):
        raise _bad(npz, f"'object_size' must be 3 positive lengths, got {size.tolist()}")
    M = _array(npz, d, "transform_object_to_hand1", 2)
    if M.shape != (4, 4):
        raise _bad(npz, f"'transform_object_to_hand1' has shape {M.shape}, expected (4, 4)")
    names = _array(npz, d, "locked_names", 1, str)
    values = _array(npz, d, "locked_values", 1)
    if len(names) != len(values):
        raise _bad(npz, "'locked_names' and 'locked_values' differ in length")
    pose = None
    if "object_position" in d and "object_rotation" in d:
        p, r = _array(npz, d, "object_position", 2), _array(npz, d, "object_rotation", 2)
        if p.shape != (len(t), 3) or r.shape != (len(t), 3):
            raise _bad(npz, "'object_position' and 'object_rotation' must be (N, 3)")
        pose = (p, r)
    text = read_text(urdf, field_error("pair.urdf", urdf, "a UTF-8 URDF"), FILE_LIMITS["urdf"])
    return Playback(
        npz, text, str(_array(npz, d, "name", 0, str)), t, q, e_idx, e_rest, size,
        str(_array(npz, d, "hand1_frame", 0, str)), M, pose,
        dict(zip(names.tolist(), values.tolist(), strict=True)),
        tuple(_array(npz, d, "package_dirs", 1, str).tolist()),
    )  # fmt: skip
