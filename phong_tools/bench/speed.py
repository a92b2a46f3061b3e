"""Speed against error: the core's cost of each approximation, and Blender for scale.

    python scripts/bench.py [--scenes blend_scenes] [--out out/bench] [--runs 5] [--quick]

(this module is what scripts/bench.py runs)

All timings of one run compare as ratios measured on the same machine at the same time:

0. Whole processes, the headline (issue 18: what a user meets): the benchmark scene extracted
   once to a scene file, then ``python -m phong_core render S -o core.exr --shading MODE`` as
   fresh processes (flat, Gouraud, Phong at 1920x1080, Phong at 3840x2160), and a fresh
   process that imports bpy, opens the .blend, builds the Phong node setup through
   phong_compare.pipeline, renders with Cycles and writes the EXR; each one warm-up (the file
   cache), then --runs rounds of every command, medians; wall time (perf_counter around the
   process) and peak RSS (wait4). Beside them, fresh processes that time each phase of the
   core (import, load, renderer set-up, first render, warm renders, EXR) from inside.
1. Target, in one process: the benchmark scene (three 512x256 UV spheres, 1920x1080, one point
   light): per-pixel Phong, Gouraud and flat, median of --runs after a warm-up, and peak memory
   (tracemalloc, a separate untimed run); Cycles (1 spp, the emission Phong node tree) and
   EEVEE renders of the same scene, median of 3.
2. Study: for each bundled scene, every shading mode x spp (1, 4, 16) x precision (float32,
   float64) x plan (full, minimal) x backend (numpy, and numba where it loads; the two give
   the same images, tests/core/test_backend_numba.py, so a numba row's error is the numpy
   row's, measured again): core wall time (median of --runs after a warm-up) and
   peak memory; error (a) against Blender Cycles rendering the same node setup at the same
   spp (1 spp: the pixel-centre ray; 4 and 16: box filter of one pixel), (b) against the
   model's own reference, per-pixel Phong at 16 spp in float64 with every term. Errors are
   mean and p99 CIEDE2000 over pixels covered in both.
3. Scaling: core time against pixel count and against triangle count (4 sizes each), with
   the fitted exponent of time ~ size^k.
4. With --batch: the batch's throughput, persistent Blender workers against --worker-per-file
   (phong_tools.bench.batch, also scripts/bench_batch.py), its tables appended to bench.md.

Outputs in --out: bench.json, speed_error.png (log-log, one marker per configuration, the
Pareto front drawn), scaling.png, bench.md (the tables docs/benchmarks.md includes).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from phong_core.cli import prog  # the name --help shows (phong <command> or the script)
from phong_core import Renderer, save_scene
from phong_core.builders import benchmark_scene, many_lights_scene
from phong_core.compare import compare
from phong_core.files import write_text
from phong_core.memory import retain_freed_memory

from .common import _LAUNCHER, ROOT, cpu_pressure, timed  # noqa: F401 - shared with the backends bench

SHADINGS = ("flat", "gouraud", "phong")
SPPS = (1, 4, 16)
PRECISIONS = ("float32", "float64")
PLANS = ("full", "minimal")


def study_backends() -> tuple[str, ...]:
    """numpy, and numba where it loads (the study's backend dimension)."""
    from phong_core import jit  # noqa: PLC0415

    return ("numpy", "numba") if jit.available() else ("numpy",)


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cpu}, {n} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}"


def peak_memory(renderer: Renderer, **kw) -> int:
    tracemalloc.start()
    try:
        renderer.render(**kw)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def error_stats(a, b, color_space):
    c = compare(a, b, color_space)
    return {"mean": c.delta_e2000["mean"], "p99": c.delta_e2000["p99"], "max": c.delta_e2000["max"],
            "coverage_mismatch": c.coverage_mismatch}


# ----------------------------------------------------------------------------- Blender side
class BlenderSide:
    """Blender through the add-on's pipeline (phong_compare.pipeline): open a .blend, extract
    it, render the Phong node setup."""

    def __init__(self):
        from phong_compare import pipeline  # noqa: PLC0415 - needs the bpy module

        self.pipeline = pipeline
        self.tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"phong_bench_{os.getpid()}"
        self.tmp.mkdir(parents=True, exist_ok=True)

    def open(self, path: Path, scale: float | None = None):
        self.scene = self.pipeline.open_blend(path)
        self.pipeline.set_size(self.scene, scale=scale)
        core, _ = self.pipeline.extract(self.scene)
        return core

    def render(self, core, shading: str, engine: str, spp: int = 1, repeats: int = 1):
        out = self.tmp / f"{engine}.exr"
        times, rgba = [], None
        with self.pipeline.phong_setup(self.scene, core, shading):
            for _ in range(repeats):
                rgba, seconds = self.pipeline.render(self.scene, engine, out, spp=spp)
                times.append(seconds)
        return rgba, statistics.median(times), times


# ----------------------------------------------------------------------------- whole processes
# A small launcher starts each measured process: a child's peak RSS (wait4's ru_maxrss) counts
# the memory of the process it was spawned from, so it must not be spawned from this one.
def run_process(cmd: list[str]) -> tuple[float, int, float]:
    """Wall seconds, peak resident memory (bytes) and CPU seconds (user + system) of one fresh
    process running ``cmd``."""
    p = subprocess.run([sys.executable, "-c", _LAUNCHER, *cmd], capture_output=True, text=True, cwd=ROOT)
    try:
        wall, rss_kb, cpu, code = p.stdout.split()[-4:]
    except ValueError:
        code = "launcher failed"
    if code != "0":
        tail = p.stderr.strip().splitlines()[-3:]
        raise RuntimeError(f"{' '.join(cmd[:4])} ... exited {code}: {' | '.join(tail)}")
    return float(wall), int(rss_kb) * 1024, float(cpu)  # Linux reports kilobytes


def process_output(cmd: list[str]) -> str:
    return subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT).stdout


CORE_PROCESSES = (("flat", None), ("gouraud", None), ("phong", None), ("phong", (3840, 2160)))


def core_command(scene_file: Path, out: Path, shading: str, resolution=None) -> list[str]:
    cmd = [sys.executable, "-m", "phong_core", "render", str(scene_file), "-o", str(out), "--shading", shading, "-q"]
    return cmd + (["--resolution", f"{resolution[0]}x{resolution[1]}"] if resolution else [])


def cycles_command(blend: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "phong_tools.bench.speed", "--cycles-process", str(blend), str(out)]


def cycles_process(blend: str, out: str) -> None:
    """The Cycles side of a user's run, as one process: import bpy, open the .blend, build the
    Phong node setup (phong_compare.pipeline, which extracts the scene for it), render one
    sample per pixel, write the EXR."""
    from phong_compare import pipeline  # noqa: PLC0415 - imports bpy

    bl_scene = pipeline.open_blend(blend)
    with pipeline.phong_setup(bl_scene, None, "phong"):
        pipeline.render(bl_scene, "cycles", out)


# Each phase of a core process timed from inside a fresh interpreter (run with ``python -c``, so
# the imports are the CLI's own): imports, scene load, renderer set-up, first render, EXR write,
# then three more renders (the warm ones, median), printed as JSON.
_PHASES = """
import json, statistics, sys, time
t = [time.perf_counter()]
import phong_core as pc
from phong_core.imageio import write_image
t.append(time.perf_counter())
scene = pc.load_scene(sys.argv[1])
pc.retain_freed_memory()  # where the CLI calls it
t.append(time.perf_counter())
r = pc.Renderer(scene)
t.append(time.perf_counter())
res = r.render(shading=sys.argv[2])
t.append(time.perf_counter())
write_image(sys.argv[3], res.rgba, scene.color_space)
t.append(time.perf_counter())
warm = []
for _ in range(3):
    t0 = time.perf_counter()
    r.render(shading=sys.argv[2])
    warm.append(time.perf_counter() - t0)
d = {k: t[i + 1] - t[i] for i, k in enumerate(("import", "load", "setup", "first_render", "write"))}
d["warm_render"] = statistics.median(warm)
print(json.dumps(d))
"""


def whole_processes(args, blender: BlenderSide | None) -> dict:
    """Section 0 of the module docstring."""
    found = sorted(Path(args.scenes).glob("*benchmark*.blend"))
    blend = found[0] if found else None
    work = Path(args.out) / "processes"
    work.mkdir(parents=True, exist_ok=True)
    if blender is not None and blend is not None:
        core_scene, source = blender.open(blend), str(blend.relative_to(ROOT) if blend.is_relative_to(ROOT) else blend)
    else:
        core_scene, source = benchmark_scene(), "phong_core.builders.benchmark_scene()"
    save_scene(core_scene, work / "benchmark")
    scene_file = work / "benchmark"  # as extraction names it: S for S.json and S.npz
    commands = {f"core_{s}" + (f"_{r[0]}x{r[1]}" if r else ""): core_command(scene_file, work / "core.exr", s, r)
                for s, r in CORE_PROCESSES}
    if blend is not None and blender is not None:
        commands["cycles"] = cycles_command(blend, work / "cycles.exr")
    phase_cmd = {s: [sys.executable, "-c", _PHASES, str(scene_file), s, str(work / "p.exr")] for s in SHADINGS}
    pressure = [cpu_pressure()]
    runs: dict[str, list] = {k: [] for k in commands}
    phases: dict[str, list] = {s: [] for s in SHADINGS}
    errors = {}
    for round_ in range(1 + args.runs):  # round 0 warms the file cache and is not counted
        for name, cmd in commands.items():
            if name in errors:
                continue
            try:
                measured = run_process(cmd)
            except (RuntimeError, OSError) as e:
                errors[name] = str(e)
                continue
            if round_:
                runs[name].append(measured)
        if round_:
            for s, cmd in phase_cmd.items():
                phases[s].append(json.loads(process_output(cmd).strip().splitlines()[-1]))
    pressure.append(cpu_pressure())
    out = {"source": source, "triangles": core_scene.triangle_count,
           "resolution": [core_scene.render.width, core_scene.render.height], "errors": errors,
           "cpu_pressure": pressure}
    for name, rr in runs.items():
        if rr:
            out[name] = {"seconds": statistics.median(r[0] for r in rr), "peak_bytes": statistics.median(r[1] for r in rr),
                         "cpu_seconds": statistics.median(r[2] for r in rr), "runs": [r[0] for r in rr]}
            print(f"  whole process {name:22s} {out[name]['seconds']:6.2f} s  peak {out[name]['peak_bytes'] / 2**20:6.0f} MiB"
                  f"  CPU {out[name]['cpu_seconds']:6.2f} s", flush=True)
    out["phases"] = {s: {k: statistics.median(p[k] for p in ph) for k in ph[0]} for s, ph in phases.items() if ph}
    for s, ph in out["phases"].items():
        print(f"  phases {s:8s} " + "  ".join(f"{k} {v:.3f}" for k, v in ph.items()), flush=True)
    return out


def targets(doc: dict) -> list[dict]:
    """Issue 18's targets against this run's figures (the bench holds the speed goals)."""
    w, t, sc = doc.get("processes", {}), doc.get("target", {}), doc.get("scaling", {})
    cyc = w.get("cycles", {}).get("seconds")
    rows = []

    def add(what, value, limit, unit="s"):
        if value is not None:
            rows.append({"target": what, "measured": value, "limit": limit, "unit": unit, "met": value <= limit})

    for s in SHADINGS:
        sec = w.get(f"core_{s}", {}).get("seconds")
        add(f"CLI {s}, whole process", sec, 1.5)
        if cyc and sec:
            add(f"CLI {s} / Cycles whole process", sec / cyc, 0.2, "x")
        mem = w.get(f"core_{s}", {}).get("peak_bytes")
        add(f"CLI {s}, peak memory", mem / 2**20 if mem else None, 400, "MiB")
    for s, ph in w.get("phases", {}).items():
        add(f"renderer set-up ({s}, fresh process)", ph["setup"], 0.3)
        add(f"first render / warm render ({s}, fresh process)", ph["first_render"] / ph["warm_render"], 1.3, "x")
    add("warm Phong, in process", t.get("core_phong_seconds"), 0.3)
    add("CLI Phong 3840x2160, whole process", w.get("core_phong_3840x2160", {}).get("seconds"), 3.0)
    for key in ("pixels", "triangles"):
        e = sc.get(f"{key}_exponent_upper")
        if e is not None:
            rows.append({"target": f"time ~ {key}^k over the upper half of the range (k <= 1.1: no worse than linear)",
                         "measured": e, "limit": 1.1, "unit": "exponent", "met": e <= 1.1})
    return rows


# ----------------------------------------------------------------------------- parts
def target(args, blender: BlenderSide | None) -> dict:
    found = sorted(Path(args.scenes).glob("*benchmark*.blend"))
    blend = found[0] if found else Path(args.scenes) / "benchmark.blend"
    out = {"scene": "benchmark"}
    core_scene = None
    if blender is not None and blend.exists():
        core_scene = blender.open(blend)
        out["source"] = str(blend.relative_to(ROOT) if blend.is_relative_to(ROOT) else blend)
    else:
        core_scene = benchmark_scene()
        out["source"] = "phong_core.builders.benchmark_scene()"
    out["triangles"] = core_scene.triangle_count
    out["resolution"] = [core_scene.render.width, core_scene.render.height]
    r = Renderer(core_scene)
    for shading in SHADINGS:
        med, times, _ = timed(r, args.runs, shading=shading)
        out[f"core_{shading}_seconds"] = med
        out[f"core_{shading}_runs"] = times
        out[f"core_{shading}_peak_bytes"] = peak_memory(r, shading=shading)
        print(f"  benchmark core {shading:8s} {med:6.3f} s  peak {out[f'core_{shading}_peak_bytes'] / 2**20:7.1f} MiB",
              flush=True)
    if getattr(args, "shadows", False):
        out["shadows"] = shadow_timings(args, core_scene)
    if blender is not None and blend.exists():
        for engine in ("cycles", "eevee"):
            try:
                _, med, times = blender.render(core_scene, "phong", engine, repeats=1 if engine == "eevee" else 3)
                if engine == "eevee":  # the first EEVEE render compiles shaders: time the next ones
                    _, med, times = blender.render(core_scene, "phong", engine, repeats=3)
                out[f"{engine}_seconds"] = med
                out[f"{engine}_runs"] = times
                print(f"  benchmark {engine:6s} {med:6.3f} s  (core Phong is {med / out['core_phong_seconds']:.1f}x faster)",
                      flush=True)
            except Exception as e:  # noqa: BLE001 - reported, the rest goes on
                out[f"{engine}_error"] = f"{type(e).__name__}: {e}"
    return out


def shadow_timings(args, core_scene=None) -> dict:
    """Hard shadows on the benchmark scene (``--shadows``): the BVH build (phong_core/shadows.py,
    median of --runs builds, apart from the renderer's set-up) and warm per-pixel Phong with and
    without shadows in the same process (medians of --runs after a warm-up)."""
    from phong_core import shadows  # noqa: PLC0415

    scene = core_scene if core_scene is not None else benchmark_scene()
    r = Renderer(scene)
    builds = [shadows.build(r.geometry).seconds for _ in range(args.runs)]
    off, off_runs, _ = timed(r, args.runs, shading="phong")
    on, on_runs, res = timed(r, args.runs, shading="phong", shadows=True)
    from phong_core import jit  # noqa: PLC0415

    compiled = None
    if jit.available():  # the numba backend: numpy shading, the compiled BVH traversal (the same image)
        compiled, compiled_runs, res_c = timed(r, args.runs, shading="phong", shadows=True, backend="numba")
        assert np.array_equal(res_c.rgba, res.rgba), "the compiled traversal changed the image"
    out = {"triangles": scene.triangle_count, "resolution": [scene.render.width, scene.render.height],
           "bvh_build_seconds": statistics.median(builds), "bvh_build_runs": builds,
           "bvh_nodes": res.stats["bvh_nodes"], "shadow_rays": res.stats["shadow_rays"],
           "samples_covered": res.stats["samples_covered"], "phong_seconds": off, "phong_runs": off_runs,
           "phong_shadows_seconds": on, "phong_shadows_runs": on_runs, "load": cpu_pressure(),
           "phong_shadows_numba_seconds": compiled, "phong_shadows_numba_runs": compiled_runs if compiled else None}
    print(f"  benchmark shadows: BVH build {out['bvh_build_seconds']:.3f} s ({out['bvh_nodes']:,} nodes); Phong "
          f"{off:.3f} s, with shadows {on:.3f} s ({out['shadow_rays']:,} shadow rays)"
          + (f", compiled traversal {compiled:.3f} s" if compiled else ""), flush=True)
    return out


def shadows_markdown(sh: dict, date: str = "", machine_name: str = "") -> str:
    w, h = sh["resolution"]
    rays = sh["shadow_rays"]
    extra = sh["phong_shadows_seconds"] - sh["phong_seconds"]
    return "\n".join([
        f"Measured by `python scripts/bench.py --only-shadows`" + (f" on {machine_name}, {date}" if machine_name else "")
        + f" (machine at the time: {sh['load']})." if sh.get("load") else ".", "",
        f"Hard shadows (`--shadows`, docs/model.md) on the benchmark scene ({sh['triangles']:,} triangles, {w}x{h}, "
        f"one point light), in one process; with `--backend numba` the numpy backend shades and a compiled loop "
        f"traverses the BVH (the same image):", "",
        "| step | time (s) | |", "|---|---:|---|",
        f"| BVH build (once per renderer, apart from the set-up; median of {len(sh['bvh_build_runs'])}) | "
        f"{sh['bvh_build_seconds']:.3f} | {sh['bvh_nodes']:,} nodes, {sh['triangles']:,} triangles |",
        f"| core Phong, warm, no shadows | {sh['phong_seconds']:.3f} | {sh['samples_covered']:,} covered pixels |",
        f"| core Phong, warm, shadows | {sh['phong_shadows_seconds']:.3f} | {rays:,} shadow rays "
        f"({extra / max(rays, 1) * 1e6:.1f} us per ray above the render without them) |",
    ] + ([f"| core Phong, warm, shadows, `--backend numba` (compiled traversal) | {sh['phong_shadows_numba_seconds']:.3f} | "
          f"{(sh['phong_shadows_numba_seconds'] - sh['phong_seconds']) / max(rays, 1) * 1e6:.2f} us per ray above the "
          "numpy render without them |"] if sh.get("phong_shadows_numba_seconds") else [])) + "\n"


def plan_speedup(args) -> dict:
    """16 point lights of which 12 cannot change a pixel, 1280x1280: the render with the plan
    against the render without one (every term of every light, float64), and in between the
    render with every term at the plan's precision, so the two parts of the gain are apart."""
    sc = many_lights_scene(1280, 1280)
    r = Renderer(sc)
    none_s, _, none = timed(r, args.runs, plan="full")  # no plan: precision 'auto' means float64 here
    full32_s, _, _ = timed(r, args.runs, plan="full", precision="float32")
    min_s, _, minimal = timed(r, args.runs, plan="minimal")
    err = error_stats(minimal.rgba, none.rgba, sc.color_space)
    out = {"lights": len(sc.lights), "lights_evaluated": minimal.stats["lights_evaluated"],
           "resolution": [sc.render.width, sc.render.height], "samples_covered": minimal.stats["samples_covered"],
           "no_plan_precision": none.stats["precision"], "plan_precision": minimal.stats["precision"],
           "no_plan_seconds": none_s, "every_term_float32_seconds": full32_s, "minimal_seconds": min_s,
           "speedup": none_s / min_s, "speedup_terms_and_culling": full32_s / min_s,
           "max_delta_e2000": err["max"], "culled_error_bound": minimal.plan.culled_error,
           "max_abs_linear": float(np.abs(minimal.rgba - none.rgba).max())}
    print(f"  plan: {out['lights']} lights, {out['lights_evaluated']} evaluated: {none_s:.3f} s without a plan "
          f"({out['no_plan_precision']}), {full32_s:.3f} s every term in float32, {min_s:.3f} s with the plan "
          f"({out['speedup']:.2f}x; terms, culling and x^n by squaring alone {out['speedup_terms_and_culling']:.2f}x), "
          f"max ΔE2000 {err['max']:.2g}", flush=True)
    return out


def study_scene(path: Path, args, blender: BlenderSide | None) -> dict:
    core_scene = blender.open(path, args.scale) if blender is not None else None
    entry = {"scene": path.stem, "triangles": core_scene.triangle_count,
             "resolution": [core_scene.render.width, core_scene.render.height], "configs": []}
    r = Renderer(core_scene)
    ref = r.render(shading="phong", spp=16, precision="float64", plan="full").rgba
    cs = core_scene.color_space
    cycles, blender_times = {}, {}
    for shading in SHADINGS:
        for spp in SPPS:
            try:
                rgba, sec, _ = blender.render(core_scene, shading, "cycles", spp)
                cycles[(shading, spp)] = rgba
                blender_times[f"cycles_{shading}_{spp}spp"] = sec
            except Exception as e:  # noqa: BLE001
                entry.setdefault("errors", []).append(f"cycles {shading} {spp} spp: {e}")
        if args.eevee:
            try:
                _, sec, _ = blender.render(core_scene, shading, "eevee")
                blender_times[f"eevee_{shading}"] = sec
            except Exception as e:  # noqa: BLE001
                entry.setdefault("errors", []).append(f"eevee {shading}: {e}")
    entry["blender_seconds"] = blender_times
    for shading in SHADINGS:
        for spp in SPPS:
            for precision in PRECISIONS:
                for plan, backend in ((pl, b) for pl in PLANS for b in study_backends()):
                    kw = dict(shading=shading, spp=spp, precision=precision, plan=plan, backend=backend)
                    med, _, res = timed(r, args.runs, **kw)
                    cfg = {**kw, "seconds": med, "peak_bytes": peak_memory(r, **kw),
                           "vs_reference": error_stats(res.rgba, ref, cs)}
                    if (shading, spp) in cycles:
                        cfg["vs_cycles"] = error_stats(res.rgba, cycles[(shading, spp)], cs)
                    entry["configs"].append(cfg)
    print(f"  {path.stem}: {len(entry['configs'])} configurations", flush=True)
    return entry


def scaling(args) -> dict:
    out = {"pixels": [], "triangles": []}
    for w, h in ((480, 270), (960, 540), (1920, 1080), (3840, 2160)):
        r = Renderer(benchmark_scene(128, 64, w, h))
        med, _, _ = timed(r, max(3, args.runs // 2))
        out["pixels"].append({"width": w, "height": h, "pixels": w * h, "seconds": med})
    for seg in (64, 128, 256, 512, 1024):
        r = Renderer(benchmark_scene(seg, seg // 2, 960, 540))
        med, _, _ = timed(r, max(3, args.runs // 2))
        out["triangles"].append({"segments": seg, "triangles": r.geometry.face_count, "seconds": med})
    for key, xs in (("pixels", "pixels"), ("triangles", "triangles")):
        x = np.log([d[xs] for d in out[key]])
        y = np.log([d["seconds"] for d in out[key]])
        out[f"{key}_exponent"] = float(np.polyfit(x, y, 1)[0])
        # the top half of the range, where fixed per-render costs matter least
        out[f"{key}_exponent_upper"] = float(np.polyfit(x[-3:], y[-3:], 1)[0])
    print(f"  scaling: time ~ pixels^{out['pixels_exponent']:.2f}, ~ triangles^{out['triangles_exponent']:.2f}", flush=True)
    return out


# ----------------------------------------------------------------------------- outputs
def pareto(points):
    """Indices of the points no other point beats in both time and error (lower is better)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot_speed_error(path: Path, study: list[dict], key: str = "vs_reference") -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    colors = {"flat": "#d95f02", "gouraud": "#7570b3", "phong": "#1b9e77"}
    markers = {1: "o", 4: "s", 16: "D"}
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    pts, labels = [], []
    for row in aggregate(study):
        t, e = row["time"], max(row["ref" if key == "vs_reference" else "cyc"], 1e-4)
        shading, spp, precision, plan = row["shading"], row["spp"], row["precision"], row["plan"]
        pts.append((t, e))
        labels.append((shading, spp, precision, plan, row["backend"]))
        numba = row["backend"] == "numba"
        ax.scatter(t, e, color=colors[shading], marker=markers[spp], s=46 if plan == "minimal" else 26,
                   facecolors=colors[shading] if precision == "float32" else "none", linewidths=1.2,
                   alpha=0.9, edgecolors="black" if numba else colors[shading])
    front = pareto(pts)
    fx, fy = zip(*sorted(pts[i] for i in front))
    ax.step(fx, fy, where="post", color="0.3", lw=1, ls="--", label="Pareto front")
    for i in front:
        s, n, p, pl, b = labels[i]
        ax.annotate(f"{s} {n}spp {p[5:]} {pl} {b}", pts[i], fontsize=6, xytext=(4, 3), textcoords="offset points")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("core time relative to Phong 1 spp float32 minimal numpy (geometric mean over scenes)")
    ax.set_ylabel("ΔE2000 p99 vs reference (Phong 16 spp float64), median over scenes")
    from matplotlib.lines import Line2D  # noqa: PLC0415

    handles = [Line2D([], [], color=c, marker="o", ls="", label=s) for s, c in colors.items()]
    handles += [Line2D([], [], color="0.4", marker=m, ls="", label=f"{n} spp") for n, m in markers.items()]
    handles += [Line2D([], [], color="0.4", marker="o", ls="", markerfacecolor="none", label="float64 (hollow)"),
                Line2D([], [], color="0.4", marker="o", ls="", markeredgecolor="black", label="numba (black edge)"),
                Line2D([], [], color="0.3", ls="--", label="Pareto front")]
    ax.legend(handles=handles, fontsize=7, loc="upper right")
    ax.set_title("Speed against error of each approximation (big markers: minimal plan)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_scaling(path: Path, sc: dict) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.4), dpi=110)
    for ax, key, label in ((axes[0], "pixels", "pixels"), (axes[1], "triangles", "triangles")):
        x = [d[key] for d in sc[key]]
        y = [d["seconds"] for d in sc[key]]
        ax.loglog(x, y, "o-")
        ax.set_xlabel(label)
        ax.set_ylabel("core Phong time (s)")
        ax.set_title(f"time ~ {label}^{sc[f'{key}_exponent']:.2f}")
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _faster(other: float | None, sec: float | None) -> str:
    if not other or not sec:
        return ""
    return f"{other / sec:.1f}x faster" if other >= sec else f"{sec / other:.1f}x slower"


def markdown(doc: dict) -> str:
    t = doc["target"]
    lines = [f"Measured by `python scripts/bench.py` on {doc['machine']}, {doc['date']}."
             + (f" The machine was shared while it ran (at the start: {doc['load'][0]}; at the end: "
                f"{doc['load'][-1]}): absolute times are those of a busy machine, ratios measured in the run "
                "are what compares." if any(doc.get("load", [])) else ""), ""]
    w = doc.get("processes")
    if w:
        cyc = w.get("cycles", {}).get("seconds")
        lines += ["**Whole process**, what a user meets (benchmark scene: three 512x256 UV spheres, "
                  f"{w['triangles']:,} triangles, {w['resolution'][0]}x{w['resolution'][1]}, one point light, "
                  f"extracted once from `{w['source']}`): `python -m phong_core render S -o core.exr --shading MODE` "
                  "as a fresh process, against a fresh process that imports bpy, opens the .blend, builds the "
                  "Phong node setup (which extracts the scene), renders one Cycles sample per pixel and writes the "
                  f"EXR; median of {doc['runs']} processes each after one warm-up, all in the same run"
                  + (f" (machine at the start and end: {w['cpu_pressure'][0]}; {w['cpu_pressure'][1]})"
                     if any(w.get("cpu_pressure", [])) else "") + ":", "",
                  "| renderer (whole process) | time (s) | CPU time (s) | peak memory (MiB) | vs Cycles (whole process) |",
                  "|---|---:|---:|---:|---:|"]
        for s, r in CORE_PROCESSES:
            name = f"core_{s}" + (f"_{r[0]}x{r[1]}" if r else "")
            if name in w:
                label = f"core {s}" + (f" {r[0]}x{r[1]}" if r else "")
                lines.append(f"| {label} | {w[name]['seconds']:.2f} | {w[name]['cpu_seconds']:.2f} | "
                             f"{w[name]['peak_bytes'] / 2**20:.0f} | {_faster(cyc, w[name]['seconds']) if not r else ''} |")
        if cyc:
            lines.append(f"| Blender Cycles (bpy: open, Phong node setup, 1 sample, EXR) | {cyc:.2f} | "
                         f"{w['cycles']['cpu_seconds']:.2f} | {w['cycles']['peak_bytes'] / 2**20:.0f} | |")
        for name, err in w.get("errors", {}).items():
            lines.append(f"| {name} | failed: {err[:60]} | | |")
        ph = w.get("phases", {}).get("phong")
        if ph:
            lines += ["", "Inside a fresh core process (Phong, median of as many processes): imports "
                      f"{ph['import']:.2f} s, scene load {ph['load']:.2f} s, renderer set-up {ph['setup']:.2f} s, "
                      f"first render {ph['first_render']:.2f} s (then warm renders {ph['warm_render']:.2f} s), "
                      f"EXR {ph['write']:.2f} s; the rest of the whole-process time is the interpreter's start and exit."]
    lines += ["", "**In one process**, warm (median of "
              f"{doc['runs']} renders after a warm-up; peak = the largest traced allocation of one render):", "",
              "| renderer (in process, warm) | time (s) | peak traced memory (MiB) | vs the Cycles render |",
              "|---|---:|---:|---:|"]
    cyc = t.get("cycles_seconds")
    for s in SHADINGS:
        sec = t[f"core_{s}_seconds"]
        lines.append(f"| core {s} | {sec:.3f} | {t[f'core_{s}_peak_bytes'] / 2**20:.0f} | {_faster(cyc, sec)} |")
    sh = t.get("shadows")
    if sh:
        lines.append(f"| core phong, shadows (`--shadows`; BVH build {sh['bvh_build_seconds']:.3f} s apart) | "
                     f"{sh['phong_shadows_seconds']:.3f} | | {_faster(cyc, sh['phong_shadows_seconds'])} |")
    for e in ("cycles", "eevee"):
        if f"{e}_seconds" in t:
            lines.append(f"| Blender {e.upper() if e == 'eevee' else 'Cycles'} render (1 sample, Phong node tree) | {t[f'{e}_seconds']:.3f} | | |")
        elif f"{e}_error" in t:
            lines.append(f"| Blender {e} | failed: {t[f'{e}_error'][:60]} | | |")
    if doc.get("targets"):
        lines += ["", "**Speed goals** (issue 18) in this run:", "", "| goal | measured | limit | |", "|---|---:|---:|:-:|"]
        for row in doc["targets"]:
            lines.append(f"| {row['target']} | {row['measured']:.3g} {row['unit']} | {row['limit']:g} | "
                         f"{'met' if row['met'] else '**not met**'} |")
    pl = doc.get("plan")
    if pl and "no_plan_seconds" in pl:
        w, h = pl["resolution"]
        lines += ["", f"**Modelling only what a scene needs** (`many_lights_scene`, {w}x{h}, "
                  f"{pl['samples_covered']:,} covered pixels): {pl['lights']} point lights of which "
                  f"{pl['lights'] - pl['lights_evaluated']} cannot change a pixel. Without a plan (every term of "
                  f"every light, {pl['no_plan_precision']}) {pl['no_plan_seconds']:.3f} s; with the plan "
                  f"({pl['lights_evaluated']} lights, zero terms skipped, x^n by squaring, {pl['plan_precision']}) "
                  f"{pl['minimal_seconds']:.3f} s: **{pl['speedup']:.2f}x**. Of that, skipping terms, culling "
                  f"lights and the integer power give {pl['speedup_terms_and_culling']:.2f}x ({pl['every_term_float32_seconds']:.3f} s with "
                  f"every term in float32) and the precision choice the rest. Max ΔE2000 against the render "
                  f"without a plan {pl['max_delta_e2000']:.2g}, max linear difference {pl['max_abs_linear']:.2g} "
                  f"(the plan's bound for the culled lights: {pl['culled_error_bound']:.2g})."]
    sc = doc.get("scaling")
    if sc:
        last = lambda rows, k: math.log(rows[-1]["seconds"] / rows[-2]["seconds"]) / math.log(rows[-1][k] / rows[-2][k])
        lines += ["", f"**Scaling** (core Phong, benchmark spheres): time ~ pixels^{sc['pixels_exponent']:.2f} "
                  f"({sc['pixels'][0]['pixels']:,} to {sc['pixels'][-1]['pixels']:,} pixels; "
                  f"{last(sc['pixels'], 'pixels'):.2f} between the two largest), "
                  f"~ triangles^{sc['triangles_exponent']:.2f} ({sc['triangles'][0]['triangles']:,} to "
                  f"{sc['triangles'][-1]['triangles']:,} triangles at 960x540; "
                  f"{last(sc['triangles'], 'triangles'):.2f} between the two largest). Sub-linear because part of the "
                  "work depends on the other count (the triangles' set-up whatever the image size, the covered "
                  "pixels' shading whatever the triangle count); the exponents approach 1 as one count grows."]
    return "\n".join(lines) + "\n"


def study_markdown(doc: dict) -> str:
    """The speed-against-error table (docs/benchmarks.md's study-bench section), with how the
    run was made: its own section, so ``--only-study`` regenerates it without the rest."""
    lines = []
    if doc.get("study"):
        lines += ["**Speed against error**, every configuration, averaged over the bundled scenes "
                  "(time relative to Phong 1 spp float32 minimal numpy, geometric mean over scenes; ΔE2000 p99 "
                  "against the reference = Phong 16 spp float64 full numpy, and against Cycles at the same spp, "
                  "median over scenes):", "",
                  "| shading | spp | precision | plan | backend | relative time | ΔE p99 vs reference | ΔE p99 vs Cycles | Pareto |",
                  "|---|---:|---|---|---|---:|---:|---:|:-:|"]
        rows = aggregate(doc["study"])
        front = set(pareto([(r["time"], max(r["ref"], 1e-4)) for r in rows]))
        for i, r in sorted(enumerate(rows), key=lambda t: t[1]["time"]):
            lines.append(f"| {r['shading']} | {r['spp']} | {r['precision']} | {r['plan']} | {r['backend']} | "
                         f"{r['time']:.2f} | {r['ref']:.3g} | {r['cyc']:.3g} | {'*' if i in front else ''} |")
    if lines:
        n = len(doc["study"])
        cmd = f"python scripts/bench.py {doc.get('study_args', '')}".strip()
        lines.insert(0, f"Measured by `{cmd}`" +
                     f" on {doc['machine']}, {doc['date']} ({n} bundled scenes, median of {doc['runs']} "
                     f"renders after a warm-up per configuration; machine at the start and end: "
                     f"{' ; '.join(x for x in doc.get('load', []) if x)}). The two backends give the same "
                     "images (tests/core/test_backend_numba.py), so a numba row's errors are its numpy "
                     "row's, measured again.\n")
    return "\n".join(lines) + "\n"


def aggregate(study):
    groups = {}
    for s in study:
        base = next(c["seconds"] for c in s["configs"] if c["shading"] == "phong" and c["spp"] == 1
                    and c["precision"] == "float32" and c["plan"] == "minimal" and c.get("backend", "numpy") == "numpy")
        for c in s["configs"]:
            k = (c["shading"], c["spp"], c["precision"], c["plan"], c.get("backend", "numpy"))
            groups.setdefault(k, []).append((c["seconds"] / base, c["vs_reference"]["p99"],
                                             c.get("vs_cycles", {}).get("p99", float("nan"))))
    rows = []
    for (sh, spp, pr, pl, be), v in groups.items():
        rows.append({"shading": sh, "spp": spp, "precision": pr, "plan": pl, "backend": be,
                     "time": float(np.exp(np.mean(np.log([a for a, _, _ in v])))),
                     "ref": float(np.median([b for _, b, _ in v])), "cyc": float(np.nanmedian([c for _, _, c in v]))})
    return rows


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--cycles-process"]:  # one of section 0's processes (internal)
        cycles_process(*argv[1:3])
        return 0
    ap = argparse.ArgumentParser(prog=prog("scripts/bench.py"), description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default=str(ROOT / "blend_scenes"), help="folder of .blend files")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench"))
    ap.add_argument("--runs", type=int, default=5, help="timed runs per configuration (median), after a warm-up")
    ap.add_argument("--scale", type=float, default=None, help="scale the study scenes' resolution")
    ap.add_argument("--only", default=None, help="comma list of scene names for the study (default: all)")
    ap.add_argument("--skip", default="benchmark", help="comma list of name parts: scenes left out of the study")
    ap.add_argument("--no-eevee", dest="eevee", action="store_false", help="no EEVEE renders in the study")
    ap.add_argument("--no-study", action="store_true")
    ap.add_argument("--only-study", action="store_true",
                    help="only the speed-against-error study (with --publish: its table, docs/benchmarks.md's "
                         "study-bench section, and its plot)")
    ap.add_argument("--no-processes", action="store_true", help="no whole-process timings (section 0)")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--quick", action="store_true", help="1 run, 2 scenes at quarter size, no scaling (a smoke test)")
    ap.add_argument("--batch", choices=("small", "demo", "all"), default=None,
                    help="also the batch-throughput section (phong_tools.bench.batch, as scripts/bench_batch.py: "
                         "persistent workers against --worker-per-file; 'all': the small scenes and the demo)")
    ap.add_argument("--backends", action="store_true",
                    help="also the backend section (phong_tools.bench.backends: numpy against numba and llvmpipe)")
    ap.add_argument("--only-backends", action="store_true", help="only the backend section")
    ap.add_argument("--shadows", action="store_true",
                    help="also time hard shadows on the benchmark scene (BVH build, Phong with --shadows)")
    ap.add_argument("--only-shadows", action="store_true",
                    help="only the shadow timings (with --publish: docs/benchmarks.md's shadow-bench section)")
    ap.add_argument("--publish", action="store_true",
                    help="copy the plots to docs/img/ and the tables into docs/benchmarks.md between its bench markers")
    args = ap.parse_args(argv)
    retain_freed_memory()  # as the CLI and the batch do (phong_core/memory.py)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    if args.quick:
        args.runs, args.scale, args.no_scaling = 1, args.scale or 0.25, True
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.only_shadows:  # the core alone: no Blender
        print("shadows (benchmark scene, in process):", flush=True)
        sh = shadow_timings(args)
        md = shadows_markdown(sh, time.strftime("%Y-%m-%d"), machine())
        write_text(out / "bench_shadows.json", json.dumps(sh, indent=1))
        write_text(out / "bench_shadows.md", md)
        print(md)
        if args.publish:
            from phong_tools.studies.doc_sections import replace_section  # noqa: PLC0415

            replace_section(ROOT / "docs" / "benchmarks.md", "shadow-bench", md.rstrip("\n"))
            print(f"published the shadow table to {ROOT / 'docs' / 'benchmarks.md'}")
        return 0
    try:
        blender = BlenderSide()
    except ImportError as e:
        print(f"error: the Blender side is not available ({e}); run with the project's .venv", file=sys.stderr)
        return 2
    doc = {"machine": machine(), "date": time.strftime("%Y-%m-%d"), "runs": args.runs, "load": [cpu_pressure()]}
    if args.backends or args.only_backends:
        from . import backends as bench_backends  # noqa: PLC0415

        print("backends (benchmark scene):", flush=True)
        doc["backends"] = bench_backends.backend_section(args, blender)
        md = bench_backends.markdown(doc["backends"])
        write_text(out / "bench_backends.md", md)
        write_text(out / "bench_backends.json", json.dumps({**doc, "backends": doc["backends"]}, indent=1))
        print(md)
        if args.publish:
            bench_backends.publish(md)
        if args.only_backends:
            return 0
    shown = [a for a in (argv or []) if a != "--publish"]
    if "--out" in shown:  # where this run wrote its files is no part of how it was measured
        i = shown.index("--out")
        del shown[i:i + 2]
    doc["study_args"] = " ".join(shown)
    if args.only_study:
        args.no_processes = args.no_scaling = True
    if not args.no_processes:
        print("whole processes (benchmark scene):", flush=True)
        doc["processes"] = whole_processes(args, blender)
    if not args.only_study:
        print("target (benchmark scene, in process):", flush=True)
        doc["target"] = target(args, blender)
        doc["plan"] = plan_speedup(args)
    if not args.no_study:
        blends = sorted(Path(args.scenes).glob("*.blend"))
        skip = set(filter(None, args.skip.split(",")))
        if args.only:
            keep = set(args.only.split(","))
            blends = [b for b in blends if b.stem in keep]
        blends = [b for b in blends if not any(k in b.stem for k in skip)]
        if args.quick:
            blends = blends[:2]
        print(f"study ({len(blends)} scenes):", flush=True)
        doc["study"] = []
        for b in blends:
            try:
                doc["study"].append(study_scene(b, args, blender))
            except Exception as e:  # noqa: BLE001 - a scene that fails is reported, the rest go on
                print(f"  {b.stem}: failed: {type(e).__name__}: {e}", flush=True)
                doc.setdefault("study_errors", []).append({"scene": b.stem, "error": f"{type(e).__name__}: {e}"})
        if doc["study"]:
            plot_speed_error(out / "speed_error.png", doc["study"])
    if not args.no_scaling:
        print("scaling:", flush=True)
        doc["scaling"] = scaling(args)
        plot_scaling(out / "scaling.png", doc["scaling"])
    if args.batch:
        from . import batch as bench_batch  # noqa: PLC0415

        print("batch throughput:", flush=True)
        batch_out = out / "batch"
        code = bench_batch.main(["--out", str(batch_out), *(["--only", args.batch] if args.batch != "all" else [])])
        doc["batch"] = {"exit_code": code, "results": str(batch_out / "results.md")}
        if code != 0:
            print(f"  the batch bench failed (exit {code}): see {batch_out}", flush=True)
    doc["load"].append(cpu_pressure())
    doc["targets"] = targets(doc) if "target" in doc else []
    for row in doc["targets"]:
        print(f"  {'met' if row['met'] else 'NOT met'}: {row['target']}: {row['measured']:.3g} {row['unit']} "
              f"(limit {row['limit']:g})", flush=True)
    write_text(out / "bench.json", json.dumps(doc, indent=1))
    md = (markdown(doc) if "target" in doc else "") + ("\n" + study_markdown(doc) if doc.get("study") else "")
    if doc.get("batch") and Path(doc["batch"]["results"]).exists():
        md += "\n**Batch throughput** (`--batch`, phong_tools.bench.batch):\n\n" + Path(doc["batch"]["results"]).read_text()
    write_text(out / "bench.md", md)
    print(f"wrote {out / 'bench.json'}, {out / 'bench.md'}" + (", speed_error.png" if doc.get("study") else ""))
    if args.publish:
        publish(out, doc)
    return 0


def publish(out: Path, doc: dict) -> None:
    """Plots into docs/img/, tables into docs/benchmarks.md between <!-- bench:start --> and <!-- bench:end -->."""
    import shutil  # noqa: PLC0415

    img = ROOT / "docs" / "img"
    for name in ("speed_error.png", "scaling.png"):
        if (out / name).exists():
            shutil.copy(out / name, img / f"bench_{name}")
    from phong_tools.studies.doc_sections import replace_section  # noqa: PLC0415

    readme = ROOT / "docs" / "benchmarks.md"
    if "target" in doc:  # a full run (not --only-study)
        replace_section(readme, "bench", markdown(doc).rstrip("\n"))
    if doc.get("study"):
        replace_section(readme, "study-bench", study_markdown(doc).rstrip("\n"))
    print(f"published the plots to {img} and the tables to {readme}")


def run() -> None:
    """scripts/bench.py: leave without the interpreter's teardown. Once, bpy 5.3 crashed there
    (SIGSEGV, exit 139) after an EEVEE study had written every output; the status must be ours."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # python -m phong_tools.bench.speed: the bench, or one of its processes
    run()
