"""Memory estimates, checked before anything large is allocated.

A model, a run or a sweep grid whose estimate does not fit in the memory the
machine has available is refused with an
:class:`~flexarm.exceptions.InvalidInputError` naming the input that drives
the size (``segments``, ``duration``, ``grid``), the estimate and the
available memory, instead of a ``MemoryError``, a swap storm or the kernel's
OOM killer minutes later.

**Where the memory of a model goes.** Pinocchio 4.1's ``pin.Data`` (every
``model.createData()``, and the compiled kernel's own ``pinocchio::Data``)
allocates eight dense ``nv × nv × nv`` tensors of second-order derivatives
(``d2tau_dqdq`` ... ``d2ddq_dtaudq``) whatever the algorithms used: 64 nv³
bytes. flexarm uses none of them, but cannot build a ``Data`` without them. For
the ``precise`` link model ``nv`` grows as ``12 N`` on the ADAM pair, so one
``Data`` needs 0.12 GiB at N = 10, 0.9 GiB at N = 20 and 22.8 GiB at N = 60
(the 18 GB seen before the process was killed). That cubic term is the
whole of the growth (measured: ``benchmarks/bench_memory.py``); flexarm's own
arrays grow as nv². :data:`DATA_PER_RUN` data objects are alive at the peak of
a run (measured at N = 10 and 20 on both paths).

The available memory is ``MemAvailable`` of ``/proc/meminfo`` (Linux), else
the physical pages reported by ``sysconf``; when neither is known the checks
pass (nothing to compare with).
"""

from __future__ import annotations

import math
import os

from .exceptions import InvalidInputError

__all__ = [
    "DATA_PER_RUN",
    "MAX_SEGMENTS",
    "MAX_URDF_JOINTS",
    "available_memory",
    "check_fits",
    "check_pair_size",
    "data_bytes",
    "format_bytes",
    "link_coordinates",
    "model_bytes",
    "run_bytes",
]

#: ``pin.Data`` objects alive at the peak of building and running a system.
DATA_PER_RUN = 3
#: Memory of the interpreter with flexarm, Pinocchio and NumPy loaded [B] (measured: 0.17 GiB).
BASE_BYTES = 200 * 2**20


def data_bytes(nv: int, njoints: int | None = None) -> int:
    """Bytes of one ``pin.Data`` of a model with ``nv`` velocities and ``njoints`` joints.

    64 nv³ (eight nv³ tensors of doubles), plus the nv² matrices (mass matrix,
    derivatives, ~20 of them) and the per-joint 6 × nv blocks.
    """
    nj = nv + 1 if njoints is None else njoints
    return 64 * nv**3 + 8 * 20 * nv**2 + 8 * 6 * nv * nj * 2


def model_bytes(nv: int, njoints: int | None = None, n_data: int = DATA_PER_RUN) -> int:
    """Peak bytes of building and running a system of ``nv`` velocities."""
    return BASE_BYTES + n_data * data_bytes(nv, njoints)


def run_bytes(n_samples: int, nq: int, n_theta: int) -> int:
    """Bytes of a run's record of ``n_samples`` control samples.

    Per sample the record holds the task vectors and wrenches (12 + 12 + 12 +
    12), the rotation, ``f_r``, ``q`` (``nq``), the joint angles, rates and
    commands (3 ``n_theta``), then the reported columns and the result's copies;
    counted three times over for those copies.
    """
    per_sample = 8 * (80 + nq + 4 * n_theta)
    return 3 * n_samples * per_sample


def available_memory() -> int | None:
    """Memory available to a new allocation [B], or ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"1.23 GiB"``."""
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def check_fits(field: str, value, needed: float, what: str, available: int | None = None):
    """Raise :class:`InvalidInputError` naming ``field`` if ``needed`` bytes do not fit.

    Args:
        field: The input that drives the size, as the user wrote it.
        value: Its value.
        needed: Estimated bytes.
        what: What needs them (``"the precise model with nv = 726"``).
        available: Available bytes (default :func:`available_memory`).
    """
    free = available_memory() if available is None else available
    if free is None or needed <= free:
        return
    raise InvalidInputError(
        field,
        value,
        "a size that fits in memory",
        f"{what} needs about {format_bytes(needed)}, {format_bytes(free)} available",
    )


#: Most segments per link of the ``precise`` model. Pinocchio's URDF parser
#: recurses once per joint of a chain and overflowed the C stack (a segmentation
#: fault inside ``pin.buildModelFromXML``) at 1000 segments (6000 joints deep);
#: 300 segments (1800 deep) parsed; 200 keeps a margin, and is 10× the N = 20
#: that agrees with beam theory to 0.03 %.
MAX_SEGMENTS = 200
#: Most joints in one URDF handed to Pinocchio (same parser recursion; 3600 parsed).
MAX_URDF_JOINTS = 4000


def link_coordinates(model: str, segments: int) -> int:
    """Coordinates of one flexible link in link model ``model`` (an upper bound).

    ``paper`` and ``beam``: 2 (3 with a torsion coordinate), ``beam2`` and
    ``beam2c``: 4 (5), ``precise``: 3 per segment.
    """
    if model == "precise":
        return 3 * segments
    return 5 if model in ("beam2", "beam2c") else 3


def check_pair_size(
    field: str, model: str, segments: int, n_flexible: int = 4, n_joints: int = 6
) -> int:
    """Refuse a pair whose model would not fit in memory; return its ``nv`` estimate.

    Args:
        field: The input to name (``--segments``, ``segments``).
        model: Link model.
        segments: Segments per link of ``precise``.
        n_flexible: Flexible links of the pair (ADAM: 2 per arm).
        n_joints: Actuated joints of the pair (ADAM: 3 per arm).
    """
    nv = n_joints + n_flexible * link_coordinates(model, segments)
    check_fits(
        field,
        segments,
        model_bytes(nv),
        f"the {model!r} model with {segments} segments per link (nv = {nv}; Pinocchio's "
        f"data alone is 64 nv^3 bytes, {DATA_PER_RUN} of them in a run)",
    )
    return nv
