"""phong_core.jit.warmup: the warm-up as named steps with a progress report (what the add-on's
background job shows), and every step leaving its loops compiled: a numba render afterwards
takes no compile time and equals numpy's image."""

from __future__ import annotations

import time

import numpy as np
import pytest

from phong_core import jit as jit_mod
from phong_core.builders import benchmark_scene
from phong_core.render import Renderer

numba_missing = jit_mod.status()
pytestmark = pytest.mark.skipif(bool(numba_missing), reason=numba_missing or "")


def test_progress_names_every_step_in_order_then_the_end():
    from phong_core.jit import warmup

    seen = []
    seconds = warmup.warm(dtypes=("float32",), progress=lambda *a: seen.append(a))
    labels = [f"{m} float32" for m in ("flat", "gouraud", "phong")] + ["comparison"]
    assert seen == [(i, len(labels), lab) for i, lab in enumerate(labels)] + [(len(labels), len(labels), "")]
    assert seconds > 0


def test_after_the_warm_up_a_render_compiles_nothing_and_matches_numpy():
    from phong_core.jit import warmup

    warmup.warm(dtypes=("float32",), comparison=False)
    r = Renderer(benchmark_scene(segments=24, rings=12, width=48, height=27))
    t0 = time.perf_counter()
    fast = r.render(backend="numba", precision="float32", shading="phong", threads=1)
    took = time.perf_counter() - t0
    ref = r.render(backend="numpy", precision="float32", shading="phong", threads=1)
    assert np.array_equal(fast.rgba, ref.rgba) and np.array_equal(fast.face, ref.face)
    assert took < 1.0, f"{took:.2f} s: the warm-up left a loop to compile"


def test_a_failing_step_stops_the_warm_up_with_its_error(monkeypatch):
    from phong_core.jit import warmup

    calls = []
    monkeypatch.setattr(warmup, "steps", lambda dtypes, comparison: [
        ("one", lambda: calls.append(1)), ("two", lambda: 1 / 0), ("three", lambda: calls.append(3))])
    with pytest.raises(ZeroDivisionError):
        warmup.warm(progress=lambda *a: calls.append(a))
    assert calls == [(0, 3, "one"), 1, (1, 3, "two")]
