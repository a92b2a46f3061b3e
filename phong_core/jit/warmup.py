"""Compile the kernels ahead of a first render (or load them from numba's cache): apart from
the package's __init__ because it renders through phong_core.render, which imports the package."""

from __future__ import annotations

import time

from ..builders import benchmark_scene
from ..render import Renderer


def warm(dtypes=("float32", "float64")) -> float:
    """Compile (first run) or load from the cache (later runs) every kernel for ``dtypes`` by
    rendering a tiny scene; returns the seconds it took."""
    t0 = time.perf_counter()
    r = Renderer(benchmark_scene(segments=16, rings=8, width=32, height=18))
    for dt in dtypes:
        for mode in ("flat", "gouraud", "phong"):
            r.render(backend="numba", precision=dt, shading=mode, threads=1)
    import numpy as np  # noqa: PLC0415

    from ..compare import flip_map, pixel_differences  # noqa: PLC0415 - the comparison's loops (jit/metrics.py,
    #                                                    jit/flip.py)
    pixel_differences(np.ones((2, 3)), np.zeros((2, 3)), backend="numba")
    flip_map(np.ones((4, 4, 4)), np.zeros((4, 4, 4)), backend="numba")
    return time.perf_counter() - t0
