"""Compare's time split in the bpy module: the default cube at 1920x1080 and a bundled scene at its
own size, the per-pixel metrics by colour-science against the compiled loop, interleaved.

    python scripts/compare_bench.py [--runs 9] [--scene blend_scenes/07_shading_spheres.blend]

Each case is opened once and compared once per variant to warm up (Cycles' shader compile, the
compiled loop's load from numba's cache), then ``--runs`` rounds, each Compare of every variant in
turn (``comparison.compare_steps`` run to its end in this thread, as the modal operator steps it,
Cycles on the CPU). Variants: ``colour-science`` (the comparison's metrics by colour-science, what
Compare did before) and ``compiled`` (``comparison.metrics_backend``: the compiled loop where the
scene's Core Backend renders with numba). Printed: the median of each part of the split
(``scene.phong.result.seconds_*``: extraction, core, Blender render, surface ids, comparison,
storing, total) per variant, the ratio of the totals, the CPU time, and whether the statistics
Compare stores are equal (``same_statistics``; the figures the panel shows, to the character).
The machine's load average is printed: wall-clock times on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PARTS = ("extract", "core", "blender", "surfaces", "compare", "store", "start", "total")


def _open(case: str):
    import bpy  # noqa: PLC0415

    from phong_compare import pipeline  # noqa: PLC0415

    if case == "default cube":
        bpy.ops.wm.read_homefile(use_empty=False)
        scene = bpy.context.scene
        scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1920, 1080, 100
    else:
        scene = pipeline.open_blend(Path(case))
        scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 320, 180, 100
    scene.cycles.device = "CPU"
    scene.phong.backend = "AUTO"  # numba where it loads: the core's kernels and the compiled metrics
    return scene


def run_compare(scene, variant: str) -> tuple[dict, float]:
    """One Compare of ``scene`` with the variant's metrics: (stored values, CPU seconds)."""
    from phong_compare import comparison, stats  # noqa: PLC0415
    from phong_compare.ops_common import Steps  # noqa: PLC0415

    real = comparison.metrics_backend
    if variant == "colour-science":
        comparison.metrics_backend = lambda _scene: "numpy"
    try:
        c0 = time.process_time()
        result = Steps(comparison.compare_steps(scene, scene.phong.engine)).run()
        cpu = time.process_time() - c0
    finally:
        comparison.metrics_backend = real
    comparison.store_result(scene, result.values)
    values = dict(result.values)
    values["_rows"] = stats.panel_rows(scene.phong.result)
    values["_metrics"] = real(scene) if variant == "compiled" else "numpy"
    return values, cpu


def same_statistics(a: dict, b: dict) -> list[str]:
    """The stored statistics that differ (timings aside): floats beyond a relative 1e-12 (ΔE ITP:
    1e-9, absolute below one unit: the bound of tests/core/test_compare_compiled.py, PQ's steep
    power near black amplifying last-bit differences), any other value, or a row of the panel."""
    out = []
    for k in a:
        if k.startswith("seconds_") or k == "_metrics":
            continue
        x, y = a[k], b.get(k)
        if isinstance(x, float) and isinstance(y, float):
            tol = 1e-9 if k.startswith("delta_e_itp") else 1e-12
            if abs(x - y) > tol * max(1.0, abs(x), abs(y)):
                out.append(f"{k}: {x!r} vs {y!r}")
        elif x != y:
            out.append(f"{k}: {x!r} vs {y!r}")
    return out


def bench(case: str, runs: int, variants=("colour-science", "compiled")) -> dict:
    scene = _open(case)
    for v in variants:  # warm: Cycles' kernels and shaders, numba's cache, colour-science
        run_compare(scene, v)
    got = {v: [] for v in variants}
    cpu = {v: [] for v in variants}
    for _ in range(runs):
        for v in variants:
            values, c = run_compare(scene, v)
            got[v].append(values)
            cpu[v].append(c)
    med = {v: {p: statistics.median(x[f"seconds_{p}"] for x in got[v]) for p in PARTS} for v in variants}
    diffs = same_statistics(got[variants[0]][-1], got[variants[-1]][-1])
    return {"case": case if case == "default cube" else Path(case).name,
            "size": [scene.render.resolution_x, scene.render.resolution_y], "runs": runs,
            "pixels_compared": got[variants[0]][-1]["pixels_compared"], "median_s": med,
            "cpu_s": {v: statistics.median(cpu[v]) for v in variants},
            "metrics": {v: got[v][-1]["_metrics"] for v in variants},
            "ratio": med[variants[-1]]["total"] / med[variants[0]]["total"], "differences": diffs,
            "load": " ".join(f"{x:.1f}" for x in os.getloadavg())}


def table(results: list[dict]) -> str:
    lines = ["| case | metrics | extract | core | Blender render | surface ids | comparison | storing | total (s) | CPU (s) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        for v, m in r["median_s"].items():
            lines.append(f"| {r['case']} {r['size'][0]}x{r['size'][1]} | {v} ({r['metrics'][v]}) | "
                         + " | ".join(f"{m[p]:.2f}" for p in PARTS[:-2]) + f" | {m['total']:.2f} | {r['cpu_s'][v]:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--scene", default=str(ROOT / "blend_scenes" / "07_shading_spheres.blend"))
    args = ap.parse_args(argv)
    import bpy  # noqa: PLC0415

    import phong_compare  # noqa: PLC0415

    if not hasattr(bpy.types.Material, "phong"):
        phong_compare.register()
    results = []
    for case in ("default cube", args.scene):
        r = bench(case, args.runs)
        results.append(r)
        print(f"{r['case']}: ratio compiled / colour-science {r['ratio']:.2f}, pixels compared "
              f"{r['pixels_compared']}, statistics {'equal' if not r['differences'] else r['differences']}, "
              f"load {r['load']}", flush=True)
    print(f"bpy {bpy.app.version_string}, {os.cpu_count()} cores, medians of {args.runs} interleaved runs")
    print(table(results))
    sys.stdout.flush()
    return 0 if all(not r["differences"] for r in results) else 1
