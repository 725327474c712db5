"""Keep the memory a process frees for its next allocations (glibc's malloc).

Ray casting a sweep allocates and frees tens of MB of numpy temporaries. glibc serves blocks
over its mmap threshold from fresh pages and trims the heap top after frees, so every sweep
page-faults them in again: about a tenth of the time of ``lidartune simulate`` and
``augment``. The environment variables ``MALLOC_MMAP_THRESHOLD_`` and
``MALLOC_TRIM_THRESHOLD_`` do the same, but only from a process's start.
"""

import ctypes
import ctypes.util

M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3  # glibc's <malloc.h>
MMAP_THRESHOLD_MAX = 32 << 20  # glibc's ceiling on 64-bit: larger blocks are mmap'ed anyway
SETTINGS = ((M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX), (M_TRIM_THRESHOLD, 1 << 30),
            (M_TOP_PAD, 64 << 20))


def keep_freed_memory() -> bool:
    """Blocks up to 32 MB from the heap, which is not trimmed; False where that is not glibc
    (nothing changes then)."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library('c')).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return all(mallopt(option, value) == 1 for option, value in SETTINGS)
