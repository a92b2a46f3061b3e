"""Compile the kernels ahead of a first render (or load them from numba's cache): apart from
the package's __init__ because it renders through phong_core.render, which imports the package.

``steps()`` is the work as a list of named steps (one tiny render per dtype and shading mode,
then the comparison's loops), so a caller can report progress between them (the add-on runs
them on a thread with a progress line: addon/phong_compare/jit_warmup.py); ``warm()`` runs
them all.
"""

from __future__ import annotations

import time
from typing import Callable

from ..builders import benchmark_scene
from ..render import Renderer

MODES = ("flat", "gouraud", "phong")


def steps(dtypes=("float32", "float64"), comparison: bool = True) -> list[tuple[str, Callable[[], object]]]:
    """[(label, call)]: each call compiles (first run) or loads from the cache (later runs) the
    loops of one dtype and shading mode by rendering a 32x18 scene, then (``comparison``) the
    comparison's loops (jit/metrics.py, jit/flip.py). The first step also imports numba."""
    holder = {}

    def renderer():
        if "r" not in holder:
            holder["r"] = Renderer(benchmark_scene(segments=16, rings=8, width=32, height=18), "numba")
        return holder["r"]

    out = []
    for dt in dtypes:
        for mode in MODES:
            out.append((f"{mode} {dt}", lambda dt=dt, mode=mode: renderer().render(
                backend="numba", precision=dt, shading=mode, threads=1)))
    if comparison:
        out.append(("comparison", _comparison))
    return out


def _comparison():
    import numpy as np  # noqa: PLC0415

    from ..compare import flip_map, pixel_differences  # noqa: PLC0415 - the comparison's loops

    pixel_differences(np.ones((2, 3)), np.zeros((2, 3)), backend="numba")
    flip_map(np.ones((4, 4, 4)), np.zeros((4, 4, 4)), backend="numba")


def warm(dtypes=("float32", "float64"), progress: Callable[[int, int, str], None] | None = None,
         comparison: bool = True) -> float:
    """Run every step of ``steps(dtypes)``; ``progress(done, total, label)`` is called before each
    step and once at the end (done == total, label ''). Returns the seconds it took."""
    t0 = time.perf_counter()
    todo = steps(dtypes, comparison)
    for i, (label, call) in enumerate(todo):
        if progress is not None:
            progress(i, len(todo), label)
        call()
    if progress is not None:
        progress(len(todo), len(todo), "")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """``python -m phong_core.jit.warmup``: compile (or load from numba's cache) every loop of
    both dtypes and the comparison's, printing the seconds; exit 1 naming the reason when numba
    cannot load. `make test` runs it beside the creation of the LTS venvs, so that the suite's
    workers load the loops instead of compiling them each."""
    import argparse  # noqa: PLC0415

    from .. import jit  # noqa: PLC0415

    ap = argparse.ArgumentParser(prog="python -m phong_core.jit.warmup", description=main.__doc__)
    ap.parse_args(argv)
    if not jit.available():
        print(f"numba warm-up: {jit.status()}")
        return 1
    print(f"numba warm-up: {warm():.1f} s (every loop compiled or loaded from numba's cache)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
