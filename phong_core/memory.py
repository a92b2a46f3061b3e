"""Keep freed memory in the process, so big temporaries are reused without page faults.

Rendering a scene of millions of triangles allocates and frees arrays of tens of megabytes
many times per render. glibc's malloc serves blocks above its mmap threshold (at most 32 MB)
with a fresh ``mmap`` and unmaps them when freed, so every such array is page-faulted in
again on first use: on this project's 2-core VM that doubled the render time of 3.1 M
triangles at 960x540 (1.18-1.27 s against 0.71-0.72 s, median of 4 renders, alternating
processes). Serving every block from the main heap instead (``mallopt(M_MMAP_MAX, 0)``) keeps
freed blocks for reuse. One arena (``M_ARENA_MAX = 1``) goes with it: with per-thread arenas
and no mmap the render threads' blocks were 10-15% slower on the 783k-triangle benchmark,
with one arena they are as fast as by default. The price: memory freed in the middle of the
heap goes back to the system only when the heap's top is free, so the process keeps its
peak size.

It changes the whole process, so the library never calls it by itself: the CLI and the
benchmark do, and a program embedding the core may.
"""

from __future__ import annotations

import ctypes
import sys

M_MMAP_MAX = -4  # glibc <malloc.h>
M_ARENA_MAX = -8


def retain_freed_memory() -> bool:
    """Serve every allocation from one heap (glibc); True when applied, False where the C
    library has no mallopt (not Linux, or musl). Call it early, before threads allocate."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(M_ARENA_MAX, 1) == 1 and mallopt(M_MMAP_MAX, 0) == 1
