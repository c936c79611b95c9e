"""Load ProxSuite's portable (non-SIMD) build, for bit-reproducible solves.

ProxSuite ships three builds of its Python module (portable, AVX2, AVX-512)
and picks the most vectorised one the CPU supports. The vectorised builds give
results that differ in the last bits from one solver object to the next (their
SIMD loops depend on the memory alignment of each object's workspace), so two
identical simulations drift apart by ~1e-17 per step and their CSV files differ.
The portable build is bit-reproducible and, for the small dense KKT systems of
flexarm (n of a few tens), no slower.

flexarm therefore loads the portable build when it is imported before
ProxSuite: it shows ProxSuite's loader an instruction-set probe that reports no
AVX2/AVX-512. Set the environment variable ``FLEXARM_PROXSUITE_SIMD=1`` to keep
ProxSuite's own choice. If ProxSuite was imported before flexarm, its build is
left alone and :data:`REPRODUCIBLE` is ``False``.
"""

from __future__ import annotations

import os
import sys
import types

__all__ = ["REPRODUCIBLE", "proxsuite"]


def _load():
    if "proxsuite" in sys.modules or os.environ.get("FLEXARM_PROXSUITE_SIMD", "") not in ("", "0"):
        import proxsuite

        return proxsuite
    probe = types.ModuleType("proxsuite.instructionset")
    probe.has_AVX512F = lambda: False
    probe.has_AVX2 = lambda: False
    sys.modules["proxsuite.instructionset"] = probe
    try:
        import proxsuite
    finally:
        sys.modules.pop("proxsuite.instructionset", None)
    return proxsuite


proxsuite = _load()

#: Whether the portable (bit-reproducible) ProxSuite build is in use.
REPRODUCIBLE = ".proxsuite_pywrap." in proxsuite.proxqp.dense.QP.__module__ + "."
