"""phong_tools.bench.speed's study tables with the backend dimension: times relative to the
numpy Phong 1 spp float32 minimal configuration of each scene (geometric mean over scenes),
errors the median over scenes, one row per (shading, spp, precision, plan, backend), and the
Pareto front over all of them; computed here by hand from synthetic configurations."""

from __future__ import annotations

import math

from phong_tools.bench import speed


def _cfg(shading, backend, seconds, ref, spp=1, precision="float32", plan="minimal"):
    return {"shading": shading, "spp": spp, "precision": precision, "plan": plan, "backend": backend,
            "seconds": seconds, "vs_reference": {"p99": ref}, "vs_cycles": {"p99": ref / 2}}


STUDY = [
    {"scene": "a", "configs": [_cfg("phong", "numpy", 2.0, 3.0), _cfg("phong", "numba", 1.0, 3.0),
                               _cfg("flat", "numpy", 1.0, 6.0), _cfg("flat", "numba", 0.5, 6.0)]},
    {"scene": "b", "configs": [_cfg("phong", "numpy", 4.0, 1.0), _cfg("phong", "numba", 1.0, 1.0),
                               _cfg("flat", "numpy", 4.0, 2.0), _cfg("flat", "numba", 4.0, 2.0)]},
]


def test_rows_are_relative_to_numpy_phong_per_scene_and_keep_the_backend():
    rows = {(r["shading"], r["backend"]): r for r in speed.aggregate(STUDY)}
    assert set(rows) == {(s, b) for s in ("phong", "flat") for b in ("numpy", "numba")}
    assert rows[("phong", "numpy")]["time"] == 1.0
    assert math.isclose(rows[("phong", "numba")]["time"], math.sqrt(0.5 * 0.25))
    assert math.isclose(rows[("flat", "numba")]["time"], math.sqrt(0.25 * 1.0))
    assert rows[("flat", "numpy")]["ref"] == 4.0 and rows[("phong", "numba")]["cyc"] == 1.0


def test_table_has_a_backend_column_and_the_front_spans_both_backends():
    md = speed.study_markdown({"study": STUDY, "machine": "m", "date": "d", "runs": 3, "load": ["x", "y"],
                               "study_args": "--only-study"})
    lines = [ln for ln in md.splitlines() if ln.startswith("| ") and not ln.startswith("| shading")]
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    assert [c[4] for c in cells].count("numba") == 2 and [c[4] for c in cells].count("numpy") == 2
    front = {(c[0], c[4]) for c in cells if c[-1] == "*"}
    # by hand: (time, ref) = phong numpy (1, 2), phong numba (0.354, 2), flat numpy (1, 4), flat numba (0.5, 4)
    assert front == {("phong", "numba")}
    assert md.startswith("Measured by `python scripts/bench.py --only-study` on m, d (2 bundled scenes")
