"""Keep freed memory in the process, so big temporaries are reused without page faults.

Rendering a scene of millions of triangles allocates and frees arrays of tens of megabytes
many times per render. glibc's malloc serves blocks above its mmap threshold (at most 32 MB)
with a fresh ``mmap`` and unmaps them when freed, so every such array is page-faulted in
again on first use: on this project's 2-core VM that doubled the render time of 3.1 M
triangles at 960x540 (1.45 s against 0.70 s, scripts/bench.py scaling). Serving every block
from the heap instead (``mallopt(M_MMAP_MAX, 0)``) keeps freed blocks for reuse; the price is
that memory freed in the middle of the heap goes back to the system only when the heap's top
is free, so the process keeps its peak size.

It changes the whole process, so the library never calls it by itself: the CLI and the
benchmark do, and a program embedding the core may.
"""

from __future__ import annotations

import ctypes
import sys

M_MMAP_MAX = -4  # glibc <malloc.h>


def retain_freed_memory() -> bool:
    """Serve every allocation from the heap (glibc); True when applied, False where the C
    library has no mallopt (not Linux, or musl)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(M_MMAP_MAX, 0) == 1
