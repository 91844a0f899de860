"""Keep freed medium-sized memory in the process: the evaluation's allocator setting.

An evaluation of the quadrotor problem creates and frees a few dozen NumPy arrays of 0.1-10 MB
(regression matrices, their derivatives, Gram matrices). glibc's ``malloc`` serves such blocks by
``mmap`` and gives them back to the kernel on ``free`` (above ``M_MMAP_THRESHOLD``, and by
trimming the top of the heap above ``M_TRIM_THRESHOLD``), so every new array is fresh pages that
the kernel must fault in and zero: measured 4.3 ms of system time per default evaluation of the
paper data (about 7 % of it), and 12 s of the 165 s of CPU of a default ``experiments.identify``.
:func:`retain_freed_memory` raises both thresholds (``mallopt``) so that such blocks are reused
from the heap instead: the process then keeps up to :data:`TRIM_THRESHOLD` bytes of freed memory
for reuse. It changes where arrays live, not what is computed.

Every backend calls it once per evaluating process (:func:`~evo.backends.base.evaluate_pinned`).
It does nothing on a C library without ``mallopt`` (macOS, musl), or when the environment
variable :data:`DISABLE_ENV` is ``1``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

__all__ = ["DISABLE_ENV", "MMAP_THRESHOLD", "TRIM_THRESHOLD", "retain_freed_memory"]

#: Blocks up to this size come from the heap, not from ``mmap`` (glibc's ceiling is 32 MiB).
MMAP_THRESHOLD = 16 << 20
#: Freed memory at the top of the heap is returned to the kernel beyond this size.
TRIM_THRESHOLD = 64 << 20
#: Set to ``1`` to leave the C library's allocator settings alone.
DISABLE_ENV = "EVO_DEFAULT_MALLOC"

_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3

_applied: bool | None = None  # once per process: None = not tried yet


def retain_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds once in this process (module docstring).

    Returns:
        True if the thresholds are set (now or by an earlier call), False where the C library
        has no ``mallopt``, refused the values, or :data:`DISABLE_ENV` is ``1``.
    """
    global _applied
    if _applied is None:
        _applied = _set_thresholds()
    return _applied


def _set_thresholds() -> bool:
    if os.environ.get(DISABLE_ENV) == "1":
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    # mallopt returns 1 on success; the trim threshold first, as glibc couples the two
    return bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)) and bool(
        mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    )
