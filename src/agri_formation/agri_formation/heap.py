"""Keep freed memory in the process heap for the next plan (glibc ``mallopt``).

A fan-out of the paper's mission allocates ~20 MB (the five references alone are
~9 MB: positions, velocities, accelerations of 23k samples). With glibc's default
thresholds the heap is trimmed after each plan and the next one gets its memory back
as fresh pages: ~5000 page faults per plan, which cost ~4-9 us each on the
development VM (Firecracker), about 20-45 ms per plan, more than the computation.
A process that plans repeatedly (``formation_node`` on every new leader plan, the
benchmark) therefore asks malloc once to keep up to ``trim_threshold_bytes`` free at
the top of the heap and to serve blocks below ``mmap_threshold_bytes`` from the heap.
The process keeps its peak heap (tens of MB) instead of returning it between plans.
"""

from __future__ import annotations

import ctypes
import ctypes.util

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3


def keep_freed_heap(trim_threshold_bytes: int = 256 << 20, mmap_threshold_bytes: int = 32 << 20) -> bool:
    """Set glibc's trim and mmap thresholds for this process; False where there is no
    ``mallopt`` (not glibc) or it refused."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_TRIM_THRESHOLD, trim_threshold_bytes)) and bool(
        mallopt(_M_MMAP_THRESHOLD, mmap_threshold_bytes))
